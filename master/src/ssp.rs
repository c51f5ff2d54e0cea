//! SSP 1.0 (System Structure and Parameterization, Modelica Association): a study exported as
//! an `.ssp` archive that libcosim, fmpy and OMSimulator read, and an `.ssp` (or `.ssd`) from
//! them run as a study.
//!
//! **Export** ([`export`]): `SystemStructure.ssd` with one `ssd:Component` per instance (its FMU
//! under `resources/`), a connector for every connected or recorded variable (typed, with the
//! FMU's causality as its kind), the connections, each instance's parameter values (inline
//! `ssd:ParameterValues`, or `.ssv` files), and the `ssd:DefaultExperiment` with two
//! annotations: the OSP one that libcosim reads (`osp:FixedStepAlgorithm baseStepSize`), and
//! this master's (`cosim:Study`: step, algorithm, order, tolerance, record list, and the inputs
//! that follow signals, which SSP 1.0 has no element for). The `ssd`, `ssc` and `ssv` prefixes
//! are the standard's: libcosim's parser matches them literally.
//!
//! **Import** ([`study_text`], used by [`crate::study::Study::load`] for `.ssp` and `.ssd`):
//! the archive is unpacked safely into a temporary folder, the SSD read by namespace (any
//! prefixes), and a study built from it: components and their parameter bindings (inline or
//! `.ssv`, component or system level with `component.variable` names, `prefix` honoured;
//! names that match no variable are ignored with a warning, as SSP says), connections, the
//! default experiment. The step comes from the command line, this master's annotation, the OSP
//! annotation, or a `FixedStepMaster` (OMSimulator's annotation, SSP's SimulationInformation).
//! Not supported (an error that says so): nested systems, connections to the system's own
//! connectors, transformations on connections, parameter mappings, non-FMU components.

use crate::archive::{self, Limits};
use crate::error::{Error, Result};
use crate::model_description::{Causality, ModelDescription, Value, VarType};
use crate::study::Study;
use quick_xml::events::Event;
use quick_xml::name::ResolveResult;
use quick_xml::reader::NsReader;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};

pub(crate) const NS_SSD: &str = "http://ssp-standard.org/SSP1/SystemStructureDescription";
pub(crate) const NS_SSC: &str = "http://ssp-standard.org/SSP1/SystemStructureCommon";
pub(crate) const NS_SSV: &str = "http://ssp-standard.org/SSP1/SystemStructureParameterValues";
/// OSP's annotations (libcosim's `osp:FixedStepAlgorithm`).
pub(crate) const NS_OSP: &str = "http://opensimulationplatform.com/SSP/OSPAnnotations";
pub(crate) const OSP_TYPE: &str = "com.opensimulationplatform";
/// This master's annotation: what a study has and SSP 1.0 does not.
pub(crate) const NS_COSIM: &str = "urn:x-cosim:ssp-study:1";
pub(crate) const COSIM_TYPE: &str = "org.cosim.study";

/// How [`export`] writes the archive.
#[derive(Debug, Clone, Default)]
pub struct ExportOptions {
    /// A sweep's case by name (default: the base values, no case).
    pub case: Option<String>,
    /// Parameter values in `resources/<instance>.ssv` files instead of inline.
    pub ssv: bool,
}

/// What [`export`] wrote.
#[derive(Debug, Clone)]
pub struct Exported {
    /// The `.ssp` file.
    pub path: PathBuf,
    /// The case exported.
    pub case: String,
    /// Components written.
    pub components: usize,
    /// Connections written.
    pub connections: usize,
    /// Parameters written.
    pub parameters: usize,
    /// What the SSP cannot say, each a sentence.
    pub warnings: Vec<String>,
}

fn xml_err(path: &Path, message: impl Into<String>) -> Error {
    Error::file(path, 0, 0, message.into(), None)
}

/// A double as xs:double writes it (shortest round trip; INF, -INF, NaN).
fn double(x: f64) -> String {
    if x.is_nan() {
        "NaN".into()
    } else if x.is_infinite() {
        if x > 0.0 { "INF" } else { "-INF" }.into()
    } else {
        format!("{x:?}")
    }
}

fn type_element(ty: VarType, warnings: &mut Vec<String>, name: &str) -> &'static str {
    match ty {
        VarType::Real => "<ssc:Real/>",
        VarType::Integer => "<ssc:Integer/>",
        VarType::Boolean => "<ssc:Boolean/>",
        VarType::String => "<ssc:String/>",
        VarType::Enumeration => {
            warnings.push(format!("`{name}` is an Enumeration: its connector is written as an Integer"));
            "<ssc:Integer/>"
        }
    }
}

/// `s` for an XML 1.0 attribute: the markup characters as entities, and tab, line feed and
/// carriage return as character references (a reader would turn them into spaces).
fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '&' => out.push_str("&amp;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            '\t' => out.push_str("&#9;"),
            '\n' => out.push_str("&#10;"),
            '\r' => out.push_str("&#13;"),
            c => out.push(c),
        }
    }
    out
}

/// A character XML 1.0 cannot hold, even as a reference (C0 controls but tab, line feed and
/// carriage return; U+FFFE, U+FFFF).
fn xml_forbidden(s: &str) -> Option<char> {
    s.chars().find(|&c| (c < ' ' && !matches!(c, '\t' | '\n' | '\r')) || matches!(c, '\u{FFFE}' | '\u{FFFF}'))
}

fn ssv_value(v: &Value) -> String {
    match v {
        Value::Real(x) => format!("<ssv:Real value=\"{}\"/>", double(*x)),
        Value::Integer(i) => format!("<ssv:Integer value=\"{i}\"/>"),
        Value::Boolean(b) => format!("<ssv:Boolean value=\"{b}\"/>"),
        Value::String(s) => format!("<ssv:String value=\"{}\"/>", escape(s.as_str())),
    }
}

/// An `ssv:ParameterSet` (the root of an .ssv file when `root`). Every component's set is named
/// after the case: ecos applies the sets of one name (`init(parameter_set="base")`), so it applies
/// them all.
fn parameter_set(name: &str, params: &[(String, Value)], root: bool, indent: &str) -> String {
    let mut s = String::new();
    let ns = if root { format!(" xmlns:ssv=\"{NS_SSV}\" xmlns:ssc=\"{NS_SSC}\"") } else { String::new() };
    let _ = writeln!(s, "{indent}<ssv:ParameterSet{ns} version=\"1.0\" name=\"{}\">", escape(name));
    let _ = writeln!(s, "{indent}  <ssv:Parameters>");
    for (n, v) in params {
        let _ = writeln!(
            s,
            "{indent}    <ssv:Parameter name=\"{}\">{}</ssv:Parameter>",
            escape(n.as_str()),
            ssv_value(v)
        );
    }
    let _ = writeln!(s, "{indent}  </ssv:Parameters>");
    let _ = writeln!(s, "{indent}</ssv:ParameterSet>");
    s
}

/// Writes `study` (its base values, or case `opts.case` of its sweep) as an SSP 1.0 archive.
pub fn export(study: &Study, opts: &ExportOptions, out: &Path) -> Result<Exported> {
    let mut study = study.clone();
    let mds = study.model_descriptions()?;
    study.check_sweep(&mds)?;
    let mut warnings = Vec::new();
    let (case, values) = match &opts.case {
        None => {
            if let Some(s) = &study.sweep {
                warnings.push(format!(
                    "the study's sweep ({} cases) is not exported: its base values are (--case NAME exports one case)",
                    s.len()
                ));
            }
            ("base".to_string(), Vec::new())
        }
        Some(name) => {
            let n = study.case_count();
            let found = (0..n).map(|k| study.case(k)).find(|c| &c.name == name);
            match found {
                Some(c) => (c.name, c.values),
                None => {
                    let names: Vec<String> = (0..n.min(20)).map(|k| study.case(k).name).collect();
                    return Err(Error::Usage(format!(
                        "{}: no case `{name}` (the cases: {}{})",
                        study.file.display(),
                        names.join(", "),
                        if n > 20 { ", ..." } else { "" }
                    )));
                }
            }
        }
    };
    let spec = study.spec(&mds, &values)?;

    // One archive entry per distinct FMU file, named after it.
    let mut resources: Vec<(PathBuf, String)> = Vec::new();
    for is in &spec.instances {
        if resources.iter().any(|(p, _)| *p == is.path) {
            continue;
        }
        let stem = is.path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or("fmu".into());
        let mut entry = format!("resources/{stem}.fmu");
        let mut k = 1;
        while resources.iter().any(|(_, e)| *e == entry) {
            k += 1;
            entry = format!("resources/{stem}-{k}.fmu");
        }
        resources.push((is.path.clone(), entry));
    }
    let source_of =
        |p: &Path| resources.iter().find(|(q, _)| q == p).map(|(_, e)| e.clone()).unwrap_or_default();

    // Connectors: every connected or recorded variable, per instance, in variable order.
    let mut connectors: Vec<BTreeMap<usize, ()>> = vec![BTreeMap::new(); spec.instances.len()];
    for c in &spec.connections {
        connectors[c.from.instance].insert(c.from.variable, ());
        connectors[c.to.instance].insert(c.to.variable, ());
    }
    for r in &spec.record {
        connectors[r.instance].insert(r.variable, ());
    }

    let mut ssd = String::new();
    let _ = writeln!(ssd, "<?xml version=\"1.0\" encoding=\"UTF-8\"?>");
    let _ = writeln!(
        ssd,
        "<ssd:SystemStructureDescription xmlns:ssd=\"{NS_SSD}\" xmlns:ssc=\"{NS_SSC}\" xmlns:ssv=\"{NS_SSV}\" \
         xmlns:osp=\"{NS_OSP}\" xmlns:cosim=\"{NS_COSIM}\" version=\"1.0\" name=\"{}\" generationTool=\"cosim {}\">",
        escape(study.name.as_str()),
        env!("CARGO_PKG_VERSION")
    );
    let description = if study.sweep.is_some() {
        format!(" description=\"case {}\"", escape(case.as_str()))
    } else {
        String::new()
    };
    let _ = writeln!(ssd, "  <ssd:System name=\"{}\"{description}>", escape(study.name.as_str()));
    let _ = writeln!(ssd, "    <ssd:Elements>");
    let mut ssv_files = Vec::new();
    let mut n_params = 0;
    for (i, is) in spec.instances.iter().enumerate() {
        let _ = writeln!(
            ssd,
            "      <ssd:Component name=\"{}\" type=\"application/x-fmu-sharedlibrary\" source=\"{}\">",
            escape(is.name.as_str()),
            escape(source_of(&is.path).as_str())
        );
        if !connectors[i].is_empty() {
            let _ = writeln!(ssd, "        <ssd:Connectors>");
            for &v in connectors[i].keys() {
                let var = &is.md.variables[v];
                let kind = match var.causality {
                    Causality::Input => "input",
                    Causality::Output => "output",
                    Causality::Parameter => "parameter",
                    Causality::CalculatedParameter => "calculatedParameter",
                    _ => "output",
                };
                let ty = type_element(var.ty, &mut warnings, &var.name);
                let _ = writeln!(
                    ssd,
                    "          <ssd:Connector name=\"{}\" kind=\"{kind}\">{ty}</ssd:Connector>",
                    escape(var.name.as_str())
                );
            }
            let _ = writeln!(ssd, "        </ssd:Connectors>");
        }
        let params: Vec<(String, Value)> =
            is.parameters.iter().map(|(v, x)| (is.md.variables[*v].name.clone(), x.clone())).collect();
        for (name, v) in &params {
            if let Some(c) = xml_forbidden(name).or(match v {
                Value::String(text) => xml_forbidden(text),
                _ => None,
            }) {
                return Err(Error::Usage(format!(
                    "`{}.{name}`: its value holds the character U+{:04X}, which XML 1.0 (and so SSP) cannot hold",
                    is.name, c as u32
                )));
            }
        }
        n_params += params.len();
        if !params.is_empty() {
            let _ = writeln!(ssd, "        <ssd:ParameterBindings>");
            if opts.ssv {
                let file = format!("resources/{}.ssv", is.name);
                let _ =
                    writeln!(ssd, "          <ssd:ParameterBinding source=\"{}\"/>", escape(file.as_str()));
                let text = format!(
                    "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n{}",
                    parameter_set(&case, &params, true, "")
                );
                ssv_files.push((file, text));
            } else {
                let _ = writeln!(ssd, "          <ssd:ParameterBinding>");
                let _ = writeln!(ssd, "            <ssd:ParameterValues>");
                ssd += &parameter_set(&case, &params, false, "              ");
                let _ = writeln!(ssd, "            </ssd:ParameterValues>");
                let _ = writeln!(ssd, "          </ssd:ParameterBinding>");
            }
            let _ = writeln!(ssd, "        </ssd:ParameterBindings>");
        }
        let _ = writeln!(ssd, "      </ssd:Component>");
    }
    let _ = writeln!(ssd, "    </ssd:Elements>");
    // A link from a calculated parameter into a parameter is passed once, at initialization,
    // by cosim (which reads this SSP back so). SSP has no such connection: other masters
    // (fmpy, libcosim) set connected variables at every step, which a fixed parameter refuses.
    for c in spec.connections.iter().filter(|c| spec.var(c.to).causality == Causality::Parameter) {
        warnings.push(format!(
            "connection {} -> {} links a calculated parameter into a parameter: cosim passes it once at \
             initialization, but SSP has no such connection and other SSP masters (fmpy, libcosim) set \
             it at every step, which the FMU refuses for a fixed parameter",
            spec.full_name(c.from),
            spec.full_name(c.to)
        ));
    }
    let signals = &spec.connections;
    if !signals.is_empty() {
        let _ = writeln!(ssd, "    <ssd:Connections>");
        for c in signals {
            let (a, b) = (&spec.instances[c.from.instance], &spec.instances[c.to.instance]);
            let _ = writeln!(
                ssd,
                "      <ssd:Connection startElement=\"{}\" startConnector=\"{}\" endElement=\"{}\" endConnector=\"{}\"/>",
                escape(a.name.as_str()),
                escape(a.md.variables[c.from.variable].name.as_str()),
                escape(b.name.as_str()),
                escape(b.md.variables[c.to.variable].name.as_str())
            );
        }
        let _ = writeln!(ssd, "    </ssd:Connections>");
    }
    let _ = writeln!(ssd, "  </ssd:System>");
    let _ = writeln!(
        ssd,
        "  <ssd:DefaultExperiment startTime=\"{}\" stopTime=\"{}\">",
        double(spec.start),
        double(spec.stop)
    );
    let _ = writeln!(ssd, "    <ssd:Annotations>");
    let _ = writeln!(ssd, "      <ssc:Annotation type=\"{OSP_TYPE}\">");
    let _ = writeln!(
        ssd,
        "        <osp:Algorithm><osp:FixedStepAlgorithm baseStepSize=\"{}\"/></osp:Algorithm>",
        double(spec.step)
    );
    let _ = writeln!(ssd, "      </ssc:Annotation>");
    let _ = writeln!(ssd, "    </ssd:Annotations>");
    let _ = writeln!(ssd, "  </ssd:DefaultExperiment>");
    // This master's annotation: what the study has beyond SSP 1.0.
    let _ = writeln!(ssd, "  <ssd:Annotations>");
    let _ = writeln!(ssd, "    <ssc:Annotation type=\"{COSIM_TYPE}\">");
    let algorithm = spec.algorithm.name();
    let order: Vec<&str> = spec.order.iter().map(|&i| spec.instances[i].name.as_str()).collect();
    let mut attrs = format!(
        "step=\"{}\" algorithm=\"{algorithm}\" order=\"{}\" recordEvery=\"{}\" case=\"{}\"",
        double(spec.step),
        escape(order.join(" ").as_str()),
        spec.record_every,
        escape(case.as_str())
    );
    if let Some(t) = spec.tolerance {
        attrs += &format!(" tolerance=\"{}\"", double(t));
    }
    let ad = &spec.adaptive;
    if spec.algorithm == crate::system::Algorithm::Adaptive {
        attrs += &format!(
            " rtol=\"{}\" atol=\"{}\" hMin=\"{}\"",
            double(ad.rtol),
            double(ad.atol),
            double(ad.h_min)
        );
        for (key, v) in [("hMax", ad.h_max), ("sync", ad.sync)] {
            if let Some(v) = v {
                attrs += &format!(" {key}=\"{}\"", double(v));
            }
        }
    }
    let _ = writeln!(ssd, "      <cosim:Study {attrs}>");
    for (name, rtol, atol) in
        spec.adaptive.tolerances.iter().filter(|_| spec.algorithm == crate::system::Algorithm::Adaptive)
    {
        let _ = writeln!(
            ssd,
            "        <cosim:Tolerance variable=\"{}\" rtol=\"{}\" atol=\"{}\"/>",
            escape(name.as_str()),
            double(*rtol),
            double(*atol)
        );
    }
    for r in &spec.record {
        let _ = writeln!(ssd, "        <cosim:Record variable=\"{}\"/>", escape(spec.full_name(*r).as_str()));
    }
    for (r, sig) in &spec.signals {
        let _ = writeln!(
            ssd,
            "        <cosim:Input element=\"{}\" connector=\"{}\" signal=\"{}\"/>",
            escape(spec.instances[r.instance].name.as_str()),
            escape(spec.var(*r).name.as_str()),
            escape(sig.to_toml().to_string().as_str())
        );
    }
    let _ = writeln!(ssd, "      </cosim:Study>");
    let _ = writeln!(ssd, "    </ssc:Annotation>");
    let _ = writeln!(ssd, "  </ssd:Annotations>");
    let _ = writeln!(ssd, "</ssd:SystemStructureDescription>");
    if !spec.signals.is_empty() {
        warnings.push(format!(
            "{} input(s) follow a signal of time: SSP 1.0 has no element for that, so only cosim applies them \
             (from its annotation); other tools keep the inputs at their start values",
            spec.signals.len()
        ));
    }

    // `-o DIR`: the archive goes into the folder, named after the study.
    let into_dir;
    let out = if out.is_dir() {
        into_dir = out.join(format!("{}.ssp", study.name));
        into_dir.as_path()
    } else {
        out
    };
    // The archive: written beside, renamed whole; a failed write leaves no part behind.
    if let Some(dir) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| Error::io(format!("creating {}", dir.display()), e))?;
    }
    let part = out.with_extension("ssp.part");
    let io = |e: std::io::Error| Error::io(format!("writing {}", part.display()), e);
    let zerr =
        |e: zip::result::ZipError| Error::io(format!("writing {}", part.display()), std::io::Error::other(e));
    let written = (|| -> Result<()> {
        let f = std::fs::File::create(&part).map_err(io)?;
        let mut z = zip::ZipWriter::new(f);
        let deflated =
            zip::write::SimpleFileOptions::default().compression_method(zip::CompressionMethod::Deflated);
        let stored =
            zip::write::SimpleFileOptions::default().compression_method(zip::CompressionMethod::Stored);
        z.start_file("SystemStructure.ssd", deflated).map_err(zerr)?;
        z.write_all(ssd.as_bytes()).map_err(io)?;
        for (name, text) in &ssv_files {
            z.start_file(name.as_str(), deflated).map_err(zerr)?;
            z.write_all(text.as_bytes()).map_err(io)?;
        }
        for (path, entry) in &resources {
            let bytes =
                std::fs::read(path).map_err(|e| Error::io(format!("reading {}", path.display()), e))?;
            z.start_file(entry.as_str(), stored).map_err(zerr)?;
            z.write_all(&bytes).map_err(io)?;
        }
        z.finish().map_err(zerr)?.sync_all().map_err(io)?;
        std::fs::rename(&part, out)
            .map_err(|e| Error::io(format!("renaming {} to {}", part.display(), out.display()), e))
    })();
    if let Err(e) = written {
        let _ = std::fs::remove_file(&part);
        return Err(e);
    }
    Ok(Exported {
        path: out.to_path_buf(),
        case,
        components: spec.instances.len(),
        connections: spec.connections.len(),
        parameters: n_params,
        warnings,
    })
}

// ---- import ---------------------------------------------------------------------------------

/// What the command line sets over what the SSP says (`cosim run-ssp`).
#[derive(Debug, Clone, Default)]
pub struct ImportOptions {
    /// Start time over the SSP's `DefaultExperiment`.
    pub start: Option<f64>,
    /// Stop time over the SSP's.
    pub stop: Option<f64>,
    /// Communication step (the SSP has none of its own).
    pub step: Option<f64>,
    /// Master algorithm, as in a study's `[experiment] algorithm`.
    pub algorithm: Option<String>,
    /// Apply only the parameter sets of this name (libcosim's choice of a set).
    pub parameter_set: Option<String>,
    /// Output folder (default: `results/<SSP file stem>`).
    pub out: Option<PathBuf>,
}

/// An element of the SSD, namespaces resolved.
#[derive(Debug, Clone, Default)]
struct Node {
    ns: String,
    name: String,
    attrs: Vec<(String, String)>,
    children: Vec<Node>,
    line: usize,
}

impl Node {
    fn attr(&self, name: &str) -> Option<&str> {
        self.attrs.iter().find(|(k, _)| k == name).map(|(_, v)| v.as_str())
    }

    fn is(&self, ns: &str, name: &str) -> bool {
        self.ns == ns && self.name == name
    }

    fn child(&self, ns: &str, name: &str) -> Option<&Node> {
        self.children.iter().find(|c| c.is(ns, name))
    }

    fn all<'a>(&'a self, ns: &'a str, name: &'a str) -> impl Iterator<Item = &'a Node> + 'a {
        self.children.iter().filter(move |c| c.is(ns, name))
    }

    /// Every element below, depth first.
    fn descendants(&self) -> Vec<&Node> {
        let mut out = Vec::new();
        let mut stack: Vec<&Node> = self.children.iter().rev().collect();
        while let Some(n) = stack.pop() {
            out.push(n);
            stack.extend(n.children.iter().rev());
        }
        out
    }
}

const MAX_DEPTH: usize = 64;

/// Parses an XML document into [`Node`]s (comments, text and processing instructions dropped).
fn parse_xml(text: &str, path: &Path) -> Result<Node> {
    let mut r = NsReader::from_str(text);
    r.config_mut().trim_text(true);
    let line_at = |pos: u64| {
        text.as_bytes()[..(pos as usize).min(text.len())].iter().filter(|&&b| b == b'\n').count() + 1
    };
    let mut stack: Vec<Node> = vec![Node::default()];
    loop {
        let pos = r.buffer_position();
        let (res, ev) = match r.read_resolved_event() {
            Ok(x) => x,
            Err(e) => {
                return Err(xml_err(path, format!("line {}: not well-formed XML: {e}", line_at(pos))));
            }
        };
        let ns = match res {
            ResolveResult::Bound(n) => String::from_utf8_lossy(n.as_ref()).into_owned(),
            _ => String::new(),
        };
        match ev {
            Event::Start(ref e) | Event::Empty(ref e) => {
                let mut node = Node {
                    ns,
                    name: String::from_utf8_lossy(e.local_name().as_ref()).into_owned(),
                    line: line_at(pos),
                    ..Default::default()
                };
                for a in e.attributes() {
                    let a = a.map_err(|e| xml_err(path, format!("line {}: {e}", node.line)))?;
                    let key = a.key;
                    if key.as_ref().starts_with(b"xmlns") {
                        continue;
                    }
                    let v = a
                        .unescape_value()
                        .map_err(|e| xml_err(path, format!("line {}: {e}", node.line)))?
                        .into_owned();
                    node.attrs.push((String::from_utf8_lossy(key.local_name().as_ref()).into_owned(), v));
                }
                if matches!(ev, Event::Empty(_)) {
                    if let Some(top) = stack.last_mut() {
                        top.children.push(node);
                    }
                } else {
                    if stack.len() > MAX_DEPTH {
                        return Err(xml_err(
                            path,
                            format!("line {}: elements nested deeper than {MAX_DEPTH}", node.line),
                        ));
                    }
                    stack.push(node);
                }
            }
            Event::End(_) => {
                let node = stack.pop().unwrap_or_default();
                match stack.last_mut() {
                    Some(top) => top.children.push(node),
                    None => return Err(xml_err(path, "unbalanced XML")),
                }
            }
            Event::Eof => break,
            _ => {}
        }
    }
    let mut doc = stack.pop().unwrap_or_default();
    if !stack.is_empty() {
        return Err(xml_err(path, "the XML ends inside an element"));
    }
    doc.children.pop().ok_or_else(|| xml_err(path, "no root element"))
}

fn num_attr(n: &Node, key: &str, path: &Path) -> Result<Option<f64>> {
    match n.attr(key) {
        None => Ok(None),
        Some(v) => {
            let t = v.trim();
            let x = match t {
                "INF" => f64::INFINITY,
                "-INF" => f64::NEG_INFINITY,
                "NaN" => f64::NAN,
                _ => t.parse::<f64>().map_err(|_| {
                    xml_err(path, format!("line {}: <{}> `{key}` = `{v}` is not a number", n.line, n.name))
                })?,
            };
            Ok(Some(x))
        }
    }
}

/// The value of one `ssv:Parameter` as TOML, or why not.
fn parameter_value(p: &Node, path: &Path) -> Result<toml::Value> {
    fn value<'a>(t: &'a Node, path: &Path) -> Result<&'a str> {
        t.attr("value").ok_or_else(|| xml_err(path, format!("line {}: <{}> without `value`", t.line, t.name)))
    }
    for t in &p.children {
        if t.ns != NS_SSV {
            continue;
        }
        return match t.name.as_str() {
            "Real" => Ok(toml::Value::Float(num_attr(t, "value", path)?.unwrap_or(0.0))),
            "Integer" => value(t, path)?.trim().parse::<i64>().map(toml::Value::Integer).map_err(|_| {
                xml_err(
                    path,
                    format!(
                        "line {}: Integer value `{}` is not an integer",
                        t.line,
                        value(t, path).unwrap_or("")
                    ),
                )
            }),
            "Boolean" => match value(t, path)?.trim() {
                "true" | "1" => Ok(toml::Value::Boolean(true)),
                "false" | "0" => Ok(toml::Value::Boolean(false)),
                v => Err(xml_err(path, format!("line {}: Boolean value `{v}` is not true or false", t.line))),
            },
            "String" => Ok(toml::Value::String(value(t, path)?.to_string())),
            other => Err(xml_err(
                path,
                format!(
                    "line {}: parameter `{}`: {other} values are not supported",
                    t.line,
                    p.attr("name").unwrap_or("")
                ),
            )),
        };
    }
    Err(xml_err(path, format!("line {}: parameter `{}` has no value", p.line, p.attr("name").unwrap_or(""))))
}

/// An SSD read from a file or an unpacked archive: where it is and its root element.
struct Ssd {
    /// The SSD file (messages, and the folder relative sources resolve against).
    file: PathBuf,
    /// The SSD is the one of an `.ssp` archive, unpacked into `file`'s folder.
    unpacked: bool,
    root: Node,
    /// What the user gave (`x.ssp` or `x.ssd`), for messages and the study's name.
    given: PathBuf,
}

fn read_ssd(path: &Path) -> Result<Ssd> {
    let is_ssp = path.extension().is_some_and(|e| e.eq_ignore_ascii_case("ssp"));
    let file = if is_ssp {
        // Unpacked safely, into a folder that outlives this process's runs (removed by the
        // next cosim once this process is gone: crate::output::sweep_stale_scratch).
        let dir = crate::output::scratch_dir("ssp")?.keep();
        archive::unpack(path, &dir, &Limits::default())?;
        dir.join("SystemStructure.ssd")
    } else {
        path.to_path_buf()
    };
    let text = std::fs::read_to_string(&file).map_err(|e| {
        let what = if is_ssp {
            format!("{}: no SystemStructure.ssd in the archive ({e})", path.display())
        } else {
            format!("{}: cannot read the SSD: {e}", path.display())
        };
        Error::file(path, 0, 0, what, None)
    })?;
    let root = parse_xml(&text, path)?;
    if !root.is(NS_SSD, "SystemStructureDescription") {
        return Err(xml_err(
            path,
            format!(
                "the root element is <{}> in `{}`, not ssd:SystemStructureDescription ({NS_SSD})",
                root.name, root.ns
            ),
        ));
    }
    Ok(Ssd { file, unpacked: is_ssp, root, given: path.to_path_buf() })
}

/// A relative URI of the SSD (`resources/x.fmu`, `./x.ssv`, `file:x.fmu`) as a path inside the
/// SSD's folder (the unpacked archive's, or a bare SSD's). Percent-decoded first, then checked:
/// no other scheme, not absolute, no `..`, and once resolved (links followed) still inside.
fn local_path(ssd: &Ssd, uri: &str, line: usize) -> Result<PathBuf> {
    let bad = |why: &str| Err(xml_err(&ssd.given, format!("line {line}: source `{uri}`: {why}")));
    let s = uri.trim();
    let s = s.strip_prefix("file:").unwrap_or(s);
    let Some(decoded) = percent_decode(s) else {
        return bad("its percent-encoding is not UTF-8 text");
    };
    if decoded.contains("://") || decoded.starts_with('/') || decoded.contains('\0') {
        return bad("only paths relative to the SSD are supported");
    }
    let rel = Path::new(decoded.trim_start_matches("./"));
    if rel.components().any(|c| !matches!(c, std::path::Component::Normal(_) | std::path::Component::CurDir))
    {
        return bad("`..` would lead out of the SSD's folder");
    }
    let dir = ssd.file.parent().unwrap_or(Path::new("."));
    // Absolute: the generated study resolves its paths against the SSD's folder already, and
    // a relative one would be resolved again (`sub/sub/resources/...`).
    let p = std::path::absolute(dir.join(rel)).unwrap_or_else(|_| dir.join(rel));
    if let (Ok(real), Ok(base)) = (p.canonicalize(), dir.canonicalize()) {
        if !real.starts_with(&base) {
            return bad("it is a symbolic link that leads out of the SSD's folder");
        }
    }
    Ok(p)
}

/// `%XX` sequences as bytes, the result as UTF-8 (`None` if it is not).
fn percent_decode(s: &str) -> Option<String> {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        let hex = (b[i] == b'%')
            .then(|| s.get(i + 1..i + 3))
            .flatten()
            .and_then(|h| u8::from_str_radix(h, 16).ok());
        match hex {
            Some(x) => {
                out.push(x);
                i += 3;
            }
            None => {
                out.push(b[i]);
                i += 1;
            }
        }
    }
    String::from_utf8(out).ok()
}

/// The parameter values of `element`'s bindings, in order, with the set's name: (name, value).
fn bindings(
    ssd: &Ssd,
    element: &Node,
    opts: &ImportOptions,
    warnings: &mut Vec<String>,
) -> Result<Vec<(String, toml::Value)>> {
    let mut out = Vec::new();
    let Some(pb) = element.child(NS_SSD, "ParameterBindings") else { return Ok(out) };
    for b in pb.all(NS_SSD, "ParameterBinding") {
        if b.child(NS_SSD, "ParameterMapping").is_some() {
            return Err(xml_err(
                &ssd.given,
                format!("line {}: parameter mappings (ssd:ParameterMapping) are not supported", b.line),
            ));
        }
        if let Some(t) = b.attr("type").filter(|t| *t != "application/x-ssp-parameter-set") {
            return Err(xml_err(
                &ssd.given,
                format!("line {}: parameter binding of type `{t}` is not supported", b.line),
            ));
        }
        let prefix = b.attr("prefix").unwrap_or("");
        let set: Node = match b.attr("source") {
            Some(src) => {
                let file = local_path(ssd, src, b.line)?;
                let text = crate::user_file::read_text(&file, crate::user_file::MAX_PARAMETER_SET_BYTES)
                    .map_err(|e| {
                        xml_err(&ssd.given, format!("line {}: parameter source `{src}`: {e}", b.line))
                    })?;
                let root = parse_xml(&text, &file)?;
                if !root.is(NS_SSV, "ParameterSet") {
                    return Err(xml_err(&file, format!("the root is <{}>, not ssv:ParameterSet", root.name)));
                }
                root
            }
            None => match b.child(NS_SSD, "ParameterValues").and_then(|v| v.child(NS_SSV, "ParameterSet")) {
                Some(s) => s.clone(),
                None => continue,
            },
        };
        if let Some(want) = &opts.parameter_set {
            if set.attr("name") != Some(want.as_str()) {
                continue;
            }
        }
        let Some(params) = set.child(NS_SSV, "Parameters") else { continue };
        for p in params.all(NS_SSV, "Parameter") {
            let name = p.attr("name").unwrap_or("");
            let Some(name) = name.strip_prefix(prefix) else {
                warnings.push(format!("parameter `{name}` lacks the binding's prefix `{prefix}`: ignored"));
                continue;
            };
            out.push((name.to_string(), parameter_value(p, &ssd.given)?));
        }
    }
    Ok(out)
}

/// The communication step an SSD states, if it states one, and where.
fn stated_step(ssd: &Ssd) -> Result<Option<(f64, &'static str)>> {
    let all = ssd.root.descendants();
    for n in &all {
        if n.ns == NS_COSIM && n.name == "Study" {
            if let Some(h) = num_attr(n, "step", &ssd.given)? {
                return Ok(Some((h, "the cosim:Study annotation")));
            }
        }
    }
    for n in &all {
        if n.name == "FixedStepAlgorithm" {
            if let Some(h) = num_attr(n, "baseStepSize", &ssd.given)? {
                return Ok(Some((h, "osp:FixedStepAlgorithm")));
            }
        }
    }
    for n in &all {
        if n.name == "FixedStepMaster" {
            if let Some(h) = num_attr(n, "stepSize", &ssd.given)? {
                return Ok(Some((h, "FixedStepMaster")));
            }
        }
    }
    Ok(None)
}

/// The study (as TOML text) that runs the SSP at `path` (an `.ssp` archive or an `.ssd` file),
/// with the warnings met on the way. Relative paths in the text are absolute.
pub fn study_text(path: &Path, opts: &ImportOptions) -> Result<(String, Vec<String>)> {
    use toml::Value as T;
    let ssd = read_ssd(path)?;
    let given = ssd.given.clone();
    let err = |line: usize, m: String| xml_err(&given, format!("line {line}: {m}"));
    let mut warnings = Vec::new();
    let system =
        ssd.root.child(NS_SSD, "System").ok_or_else(|| err(ssd.root.line, "no ssd:System".into()))?;
    let cosim = ssd.root.descendants().into_iter().find(|n| n.ns == NS_COSIM && n.name == "Study").cloned();

    // Components.
    let mut components: Vec<(String, PathBuf, ModelDescription, &Node)> = Vec::new();
    if let Some(el) = system.child(NS_SSD, "Elements") {
        for c in &el.children {
            if c.ns != NS_SSD {
                continue;
            }
            match c.name.as_str() {
                "Component" => {}
                "System" => {
                    return Err(err(
                        c.line,
                        format!(
                            "nested system `{}`: nested systems are not supported (flatten them into one)",
                            c.attr("name").unwrap_or("")
                        ),
                    ))
                }
                other => return Err(err(c.line, format!("ssd:{other} elements are not supported"))),
            }
            let name = c.attr("name").ok_or_else(|| err(c.line, "a component without `name`".into()))?;
            if let Some(t) = c.attr("type").filter(|t| *t != "application/x-fmu-sharedlibrary") {
                return Err(err(
                    c.line,
                    format!("component `{name}` is of type `{t}`: only FMUs are supported"),
                ));
            }
            let src =
                c.attr("source").ok_or_else(|| err(c.line, format!("component `{name}` has no `source`")))?;
            let fmu = local_path(&ssd, src, c.line)?;
            if !fmu.is_file() {
                return Err(err(c.line, format!("component `{name}`: no FMU at `{src}`")));
            }
            let xml = archive::read_model_description(&fmu, &Limits::default())?;
            let md = ModelDescription::parse(&xml, &fmu)?;
            if components.iter().any(|(n, ..)| n == name) {
                return Err(err(c.line, format!("two components are named `{name}`")));
            }
            components.push((name.to_string(), fmu, md, c));
        }
    }
    if components.is_empty() {
        return Err(err(system.line, "the system has no component".into()));
    }

    // Parameter values: each component's bindings, then the system's (`component.variable`).
    let mut values: Vec<BTreeMap<String, T>> = vec![BTreeMap::new(); components.len()];
    for (k, (_, _, _, node)) in components.iter().enumerate() {
        for (n, v) in bindings(&ssd, node, opts, &mut warnings)? {
            values[k].insert(n, v);
        }
    }
    for (n, v) in bindings(&ssd, system, opts, &mut warnings)? {
        // The longest component name that prefixes it (names may contain dots).
        let hit = components
            .iter()
            .enumerate()
            .filter(|(_, (c, ..))| n.starts_with(&format!("{c}.")))
            .max_by_key(|(_, (c, ..))| c.len());
        match hit {
            Some((k, (c, ..))) => {
                let var = n[c.len() + 1..].to_string();
                values[k].insert(var, v);
            }
            None => warnings.push(format!("system parameter `{n}` names no component: ignored")),
        }
    }
    // SSP: a value whose name matches no variable is ignored; one that cannot be set is too.
    for (k, (cname, _, md, _)) in components.iter().enumerate() {
        values[k].retain(|n, _| match md.variable(n) {
            None => {
                warnings.push(format!(
                    "component `{cname}`: parameter `{n}` matches no variable of the FMU: ignored"
                ));
                false
            }
            Some(v) if !v.settable_before_init() => {
                warnings.push(format!(
                    "component `{cname}`: `{n}` cannot be set (causality {}): ignored",
                    v.causality
                ));
                false
            }
            Some(_) => true,
        });
    }

    // Connections, output -> input (a connection written input -> output is turned round).
    let mut connections: Vec<T> = Vec::new();
    if let Some(cs) = system.child(NS_SSD, "Connections") {
        for c in cs.all(NS_SSD, "Connection") {
            let (Some(a), Some(b)) = (c.attr("startElement"), c.attr("endElement")) else {
                return Err(err(c.line, "a connection to the system's own connectors: not supported (connect the components directly)".into()));
            };
            let (ac, bc) = (c.attr("startConnector").unwrap_or(""), c.attr("endConnector").unwrap_or(""));
            if let Some(t) = c.children.iter().find(|t| t.name.ends_with("Transformation")) {
                return Err(err(
                    t.line,
                    format!("connection `{a}.{ac}` -> `{b}.{bc}`: {} is not supported", t.name),
                ));
            }
            let causality = |e: &str, v: &str| {
                components
                    .iter()
                    .find(|(n, ..)| n == e)
                    .and_then(|(_, _, md, _)| md.variable(v))
                    .map(|x| x.causality)
            };
            let feeds =
                |c: Option<Causality>| matches!(c, Some(Causality::Output | Causality::CalculatedParameter));
            let (from, to) = if !feeds(causality(a, ac)) && feeds(causality(b, bc)) {
                (format!("{b}.{bc}"), format!("{a}.{ac}"))
            } else {
                (format!("{a}.{ac}"), format!("{b}.{bc}"))
            };
            connections.push(T::Array(vec![T::String(from), T::String(to)]));
        }
    }

    // The experiment.
    let de = ssd.root.child(NS_SSD, "DefaultExperiment");
    let de_start = match de {
        Some(d) => num_attr(d, "startTime", &given)?,
        None => None,
    };
    let de_stop = match de {
        Some(d) => num_attr(d, "stopTime", &given)?,
        None => None,
    };
    let start = opts.start.or(de_start).unwrap_or(0.0);
    let stop = opts.stop.or(de_stop).ok_or_else(|| {
        xml_err(&given, "the SSP gives no stop time (ssd:DefaultExperiment stopTime): give one with --stop T")
    })?;
    let step = match opts.step {
        Some(h) => h,
        None => stated_step(&ssd)?.map(|(h, _)| h).ok_or_else(|| {
            xml_err(
                &given,
                "the SSP states no communication step (no cosim:Study or osp:FixedStepAlgorithm annotation, no \
                 FixedStepMaster): give one with `cosim run-ssp FILE --step H`",
            )
        })?,
    };
    let annotated = |k: &str| cosim.as_ref().and_then(|n| n.attr(k)).map(str::to_string);
    let algorithm = opts.algorithm.clone().or_else(|| annotated("algorithm")).unwrap_or_else(|| {
        // libcosim, fmpy and OMSimulator step a system Jacobi-style.
        "jacobi".to_string()
    });
    let mut experiment = toml::Table::new();
    experiment.insert("start".into(), T::Float(start));
    experiment.insert("stop".into(), T::Float(stop));
    experiment.insert("step".into(), T::Float(step));
    if let Some(t) = cosim.as_ref().map(|n| num_attr(n, "tolerance", &given)).transpose()?.flatten() {
        experiment.insert("tolerance".into(), T::Float(t));
    }
    experiment.insert("algorithm".into(), T::String(algorithm.clone()));
    if algorithm == "adaptive" {
        if let Some(n) = &cosim {
            experiment.insert("adaptive".into(), T::Table(adaptive_from(n, &given)?));
        }
    }
    if algorithm != "jacobi" {
        if let Some(order) = annotated("order").filter(|o| !o.trim().is_empty()) {
            experiment.insert(
                "order".into(),
                T::Array(order.split_whitespace().map(|s| T::String(s.to_string())).collect()),
            );
        }
    }

    let mut study = toml::Table::new();
    study.insert("experiment".into(), T::Table(experiment));
    let mut fmus = toml::Table::new();
    for (k, (name, fmu, _, _)) in components.iter().enumerate() {
        let mut f = toml::Table::new();
        f.insert("path".into(), T::String(fmu.display().to_string()));
        if !values[k].is_empty() {
            f.insert("parameters".into(), T::Table(values[k].clone().into_iter().collect()));
        }
        fmus.insert(name.clone(), T::Table(f));
    }
    if let Some(n) = &cosim {
        for i in n.all(NS_COSIM, "Input") {
            let (Some(e), Some(c), Some(s)) = (i.attr("element"), i.attr("connector"), i.attr("signal"))
            else {
                return Err(err(i.line, "cosim:Input needs element, connector and signal".into()));
            };
            let sig: toml::Table = toml::from_str(&format!("s = {s}"))
                .map_err(|x| err(i.line, format!("cosim:Input signal `{s}`: {}", x.message())))?;
            let Some(T::Table(f)) = fmus.get_mut(e) else {
                return Err(err(i.line, format!("cosim:Input for the unknown component `{e}`")));
            };
            let inputs = f.entry("inputs").or_insert_with(|| T::Table(toml::Table::new()));
            if let T::Table(t) = inputs {
                t.insert(c.to_string(), sig["s"].clone());
            }
        }
    }
    study.insert("fmu".into(), T::Table(fmus));
    if !connections.is_empty() {
        study.insert("connections".into(), T::Array(connections));
    }
    if let Some(n) = &cosim {
        let vars: Vec<T> = n
            .all(NS_COSIM, "Record")
            .filter_map(|r| r.attr("variable"))
            .map(|v| T::String(v.into()))
            .collect();
        let mut rec = toml::Table::new();
        if !vars.is_empty() {
            rec.insert("variables".into(), T::Array(vars));
        }
        if let Some(e) = n.attr("recordEvery").and_then(|e| e.parse::<i64>().ok()) {
            rec.insert("every".into(), T::Integer(e));
        }
        if !rec.is_empty() {
            study.insert("record".into(), T::Table(rec));
        }
    }
    if let Some(out) = &opts.out {
        let out = std::path::absolute(out).unwrap_or(out.clone());
        let mut o = toml::Table::new();
        o.insert("dir".into(), T::String(out.display().to_string()));
        study.insert("output".into(), T::Table(o));
    }
    let text = toml::to_string(&study)
        .map_err(|e| Error::Usage(format!("{}: could not write the study: {e}", given.display())))?;
    let mut head = format!("# The study of {} (generated by cosim from the SSP)\n", given.display());
    if ssd.unpacked {
        if let Some(dir) = ssd.file.parent() {
            head += &format!("{UNPACKED}{}\n", dir.display());
        }
    }
    Ok((head + &text, warnings))
}

/// The study of the SSP at `path` ([`study_text`]), checked as a study file is; positions in
/// messages are the SSP's file, not the generated text's lines.
pub fn load(path: &Path, opts: &ImportOptions) -> Result<Study> {
    let (text, warnings) = study_text(path, opts)?;
    for w in &warnings {
        crate::study::warn_once(&format!("{}: {w}", path.display()));
    }
    let mut study = Study::parse(&text, path)?;
    for f in &mut study.fmus {
        (f.name.line, f.name.column, f.path_loc.line, f.path_loc.column) = (0, 0, 0, 0);
        for a in f.parameters.iter_mut().chain(f.inputs.iter_mut()) {
            (a.name.line, a.name.column, a.value.line, a.value.column) = (0, 0, 0, 0);
        }
    }
    for c in &mut study.connections {
        (c.from.line, c.from.column, c.to.line, c.to.column) = (0, 0, 0, 0);
    }
    if let Some(v) = &mut study.record.variables {
        for n in v {
            (n.line, n.column) = (0, 0);
        }
    }
    Ok(study)
}

/// The line of a study generated from an `.ssp` that names the folder it was unpacked into.
const UNPACKED: &str = "# unpacked in ";

/// The study text as the output folder's manifest hashes it: for a study generated from an
/// `.ssp`, the unpack folder (new at every run) replaced by a token, so that a rerun of the
/// same SSP into its folder is the same study.
pub(crate) fn stable_text(text: &str) -> std::borrow::Cow<'_, str> {
    let Some(line) = text.lines().nth(1).filter(|l| l.starts_with(UNPACKED)) else {
        return text.into();
    };
    let dir = &line[UNPACKED.len()..];
    text.replacen(&format!("{line}\n"), "", 1).replace(dir, "<ssp>").into()
}

/// Whether `path` names an SSP (by its extension: `.ssp` archive or `.ssd` file).
pub fn is_ssp(path: &Path) -> bool {
    path.extension().is_some_and(|e| e.eq_ignore_ascii_case("ssp") || e.eq_ignore_ascii_case("ssd"))
}

/// `[experiment.adaptive]` from cosim's annotation: the error test's attributes and its
/// per-variable `<cosim:Tolerance>` children.
fn adaptive_from(n: &Node, file: &Path) -> Result<toml::Table> {
    use toml::Value as T;
    let mut t = toml::Table::new();
    for (attr, key) in
        [("rtol", "rtol"), ("atol", "atol"), ("hMin", "h_min"), ("hMax", "h_max"), ("sync", "sync")]
    {
        if let Some(x) = num_attr(n, attr, file)? {
            t.insert(key.into(), T::Float(x));
        }
    }
    let mut tolerances = toml::Table::new();
    for c in n.all(NS_COSIM, "Tolerance") {
        let Some(var) = c.attr("variable") else { continue };
        let mut one = toml::Table::new();
        for key in ["rtol", "atol"] {
            if let Some(x) = num_attr(c, key, file)? {
                one.insert(key.into(), T::Float(x));
            }
        }
        tolerances.insert(var.to_string(), T::Table(one));
    }
    if !tolerances.is_empty() {
        t.insert("tolerances".into(), T::Table(tolerances));
    }
    Ok(t)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn doubles_read_back() {
        for x in [0.03378703, 1e-11, 8150100000.0, 2.0, -0.0, 5e-324] {
            assert_eq!(double(x).parse::<f64>().unwrap().to_bits(), x.to_bits(), "{x}");
        }
        assert_eq!(double(f64::INFINITY), "INF");
    }

    #[test]
    fn the_parser_resolves_namespaces_not_prefixes() {
        let xml = r#"<?xml version="1.0"?><!-- c --><a:Root xmlns:a="urn:x" xmlns="urn:y" k="1 &amp; 2"><b/><a:c/></a:Root>"#;
        let n = parse_xml(xml, Path::new("t.xml")).unwrap();
        assert!(n.is("urn:x", "Root"));
        assert_eq!(n.attr("k"), Some("1 & 2"));
        assert!(n.children[0].is("urn:y", "b") && n.children[1].is("urn:x", "c"));
        assert!(parse_xml("<a><b></a>", Path::new("t.xml")).is_err());
    }
}
