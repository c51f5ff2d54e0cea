//! A study written as an SSP archive: [`export`].

use super::{COSIM_TYPE, NS_COSIM, NS_OSP, NS_SSC, NS_SSD, NS_SSV, OSP_TYPE};
use crate::error::{Error, Result};
use crate::model_description::{Causality, Value, VarType};
use crate::study::{Assignment, Study};
use crate::system::{Algorithm, ConnectionSpec, InstanceSpec, RunOptions, System, SystemSpec, VarRef};
use std::collections::{BTreeSet, HashMap};
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};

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
fn parameter_set(name: &str, params: &[Parameter], root: bool, indent: &str) -> String {
    let mut s = String::new();
    let ns = if root { format!(" xmlns:ssv=\"{NS_SSV}\" xmlns:ssc=\"{NS_SSC}\"") } else { String::new() };
    let _ = writeln!(s, "{indent}<ssv:ParameterSet{ns} version=\"1.0\" name=\"{}\">", escape(name));
    let _ = writeln!(s, "{indent}  <ssv:Parameters>");
    for p in params {
        let description = match &p.from {
            Some(from) => format!(" description=\"{} at initialization\"", escape(from.as_str())),
            None => String::new(),
        };
        let _ = writeln!(
            s,
            "{indent}    <ssv:Parameter name=\"{}\"{description}>{}</ssv:Parameter>",
            escape(p.name.as_str()),
            ssv_value(&p.value)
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
    let (case, values) = chosen_case(&study, opts, &mut warnings)?;
    let mut spec = study.spec(&mds, &values)?;
    let linked = bind_parameter_links(&mut spec)?;
    let resources = resources(&spec);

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
    let elements = elements(&spec, &linked, &resources, &case, opts.ssv, &mut warnings)?;
    ssd += &elements.xml;
    ssd += &connections(&spec);
    let _ = writeln!(ssd, "  </ssd:System>");
    ssd += &default_experiment(&spec);
    ssd += &cosim_annotation(&spec, &case);
    let _ = writeln!(ssd, "</ssd:SystemStructureDescription>");
    if !spec.signals.is_empty() {
        warnings.push(format!(
            "{} input(s) follow a signal of time: SSP 1.0 has no element for that, so only cosim applies them \
             (from its annotation); other tools keep the inputs at their start values",
            spec.signals.len()
        ));
    }

    // `-o DIR`: the archive goes into the folder, named after the study.
    let out = if out.is_dir() { out.join(format!("{}.ssp", study.name)) } else { out.to_path_buf() };
    write_archive(&out, &ssd, &elements.ssv_files, &resources)?;
    Ok(Exported {
        path: out,
        case,
        components: spec.instances.len(),
        connections: spec.connections.len(),
        parameters: elements.parameters,
        warnings,
    })
}

/// The case `opts` names (its name and values), or the base values (`base`, with a warning for a
/// study that has a sweep).
fn chosen_case(
    study: &Study,
    opts: &ExportOptions,
    warnings: &mut Vec<String>,
) -> Result<(String, Vec<Assignment>)> {
    let Some(name) = &opts.case else {
        if let Some(s) = &study.sweep {
            warnings.push(format!(
                "the study's sweep ({} cases) is not exported: its base values are (--case NAME exports one case)",
                s.len()
            ));
        }
        return Ok(("base".to_string(), Vec::new()));
    };
    let n = study.case_count();
    match (0..n).map(|k| study.case(k)).find(|c| &c.name == name) {
        Some(c) => Ok((c.name, c.values)),
        None => {
            let names: Vec<String> = (0..n.min(20)).map(|k| study.case(k).name).collect();
            Err(Error::Usage(format!(
                "{}: no case `{name}` (the cases: {}{})",
                study.file.display(),
                names.join(", "),
                if n > 20 { ", ..." } else { "" }
            )))
        }
    }
}

/// One archive entry per distinct FMU file, named after it: (FMU file, entry).
fn resources(spec: &SystemSpec) -> Vec<(PathBuf, String)> {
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
    resources
}

/// The `ssd:Elements` of the system, and what they take with them.
struct Elements {
    xml: String,
    /// The .ssv files (`--ssv`): (archive entry, text).
    ssv_files: Vec<(String, String)>,
    /// Parameter values written.
    parameters: usize,
}

/// One `ssd:Component` per instance: its FMU, its connectors, its parameter values (inline, or
/// in a `.ssv` file with `ssv`).
fn elements(
    spec: &SystemSpec,
    linked: &Linked,
    resources: &[(PathBuf, String)],
    case: &str,
    ssv: bool,
    warnings: &mut Vec<String>,
) -> Result<Elements> {
    let source_of =
        |p: &Path| resources.iter().find(|(q, _)| q == p).map(|(_, e)| e.clone()).unwrap_or_default();
    let connectors = connected_variables(spec);
    let mut out = Elements { xml: String::new(), ssv_files: Vec::new(), parameters: 0 };
    let ssd = &mut out.xml;
    let _ = writeln!(ssd, "    <ssd:Elements>");
    for (i, is) in spec.instances.iter().enumerate() {
        let _ = writeln!(
            ssd,
            "      <ssd:Component name=\"{}\" type=\"application/x-fmu-sharedlibrary\" source=\"{}\">",
            escape(is.name.as_str()),
            escape(source_of(&is.path).as_str())
        );
        *ssd += &connectors_of(is, &connectors[i], warnings);
        let params = parameter_values(is, |v| linked.get(&VarRef { instance: i, variable: v }).cloned())?;
        out.parameters += params.len();
        if !params.is_empty() {
            let _ = writeln!(ssd, "        <ssd:ParameterBindings>");
            if ssv {
                let file = format!("resources/{}.ssv", is.name);
                let _ =
                    writeln!(ssd, "          <ssd:ParameterBinding source=\"{}\"/>", escape(file.as_str()));
                let text = format!(
                    "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n{}",
                    parameter_set(case, &params, true, "")
                );
                out.ssv_files.push((file, text));
            } else {
                let _ = writeln!(ssd, "          <ssd:ParameterBinding>");
                let _ = writeln!(ssd, "            <ssd:ParameterValues>");
                *ssd += &parameter_set(case, &params, false, "              ");
                let _ = writeln!(ssd, "            </ssd:ParameterValues>");
                let _ = writeln!(ssd, "          </ssd:ParameterBinding>");
            }
            let _ = writeln!(ssd, "        </ssd:ParameterBindings>");
        }
        let _ = writeln!(ssd, "      </ssd:Component>");
    }
    let _ = writeln!(ssd, "    </ssd:Elements>");
    Ok(out)
}

/// Per instance, the variables that get a connector: every connected or recorded one, in
/// variable order.
fn connected_variables(spec: &SystemSpec) -> Vec<BTreeSet<usize>> {
    let mut connectors: Vec<BTreeSet<usize>> = vec![BTreeSet::new(); spec.instances.len()];
    for c in &spec.connections {
        connectors[c.from.instance].insert(c.from.variable);
        connectors[c.to.instance].insert(c.to.variable);
    }
    for r in &spec.record {
        connectors[r.instance].insert(r.variable);
    }
    connectors
}

/// The `ssd:Connectors` of one component (none when `variables` is empty): each typed, its kind
/// the variable's causality.
fn connectors_of(is: &InstanceSpec, variables: &BTreeSet<usize>, warnings: &mut Vec<String>) -> String {
    let mut ssd = String::new();
    if variables.is_empty() {
        return ssd;
    }
    let _ = writeln!(ssd, "        <ssd:Connectors>");
    for &v in variables {
        let var = &is.md.variables[v];
        let kind = match var.causality {
            Causality::Input => "input",
            Causality::Output => "output",
            Causality::Parameter => "parameter",
            Causality::CalculatedParameter => "calculatedParameter",
            _ => "output",
        };
        let ty = type_element(var.ty, warnings, &var.name);
        let _ = writeln!(
            ssd,
            "          <ssd:Connector name=\"{}\" kind=\"{kind}\">{ty}</ssd:Connector>",
            escape(var.name.as_str())
        );
    }
    let _ = writeln!(ssd, "        </ssd:Connectors>");
    ssd
}

/// One value of an instance's parameter set.
struct Parameter {
    name: String,
    value: Value,
    /// The calculated parameter it was read from (`instance.variable`), for a study's link.
    from: Option<String>,
}

/// An instance's parameter values by variable name (`from` gives a linked one's source); an error
/// for a name or text XML cannot hold.
fn parameter_values(is: &InstanceSpec, from: impl Fn(usize) -> Option<String>) -> Result<Vec<Parameter>> {
    let params: Vec<Parameter> = (is.parameters.iter())
        .map(|(v, x)| Parameter { name: is.md.variables[*v].name.clone(), value: x.clone(), from: from(*v) })
        .collect();
    for Parameter { name, value, .. } in &params {
        if let Some(c) = xml_forbidden(name).or(match value {
            Value::String(text) => xml_forbidden(text),
            _ => None,
        }) {
            return Err(Error::Usage(format!(
                "`{}.{name}`: its value holds the character U+{:04X}, which XML 1.0 (and so SSP) cannot hold",
                is.name, c as u32
            )));
        }
    }
    Ok(params)
}

/// Each parameter bound from a study's link, with the calculated parameter it was read from.
type Linked = HashMap<VarRef, String>;

/// A study's links from calculated parameters into parameters, made values of the parameters.
/// cosim passes such a link once, in initialization mode; SSP has no connection of that kind,
/// and other masters (fmpy, libcosim, ecos) set a connected variable at every step, which a
/// fixed parameter refuses. So each destination gets the value its source takes in this case:
/// the system instantiated and initialized as a run does it (a chain of links, and the case's
/// values, included), then the source read.
fn bind_parameter_links(spec: &mut SystemSpec) -> Result<Linked> {
    let (links, stepped): (Vec<ConnectionSpec>, Vec<ConnectionSpec>) =
        spec.connections.iter().partition(|c| spec.var(c.to).causality == Causality::Parameter);
    let mut linked = Linked::new();
    if links.is_empty() {
        return Ok(linked);
    }
    let values = initialized_values(spec, &links).map_err(|e| {
        let names: Vec<String> = links.iter().map(|c| spec.full_name(c.from)).collect();
        Error::Usage(format!(
            "the values of {} (linked into parameters, so written into the SSP as values) could not be \
             computed: {e}",
            names.join(", ")
        ))
    })?;
    for (c, value) in links.iter().zip(values) {
        log::info!(
            "connection {} -> {}: exported as the value {} = {value:?} (SSP has no connection passed once at initialization)",
            spec.full_name(c.from),
            spec.full_name(c.to),
            spec.full_name(c.to),
        );
        let params = &mut spec.instances[c.to.instance].parameters;
        match params.iter_mut().find(|(v, _)| *v == c.to.variable) {
            Some(p) => p.1 = value,
            None => params.push((c.to.variable, value)),
        }
        linked.insert(c.to, spec.full_name(c.from));
    }
    spec.connections = stepped;
    Ok(linked)
}

/// The values of the links' sources after the system's initialization.
fn initialized_values(spec: &SystemSpec, links: &[ConnectionSpec]) -> Result<Vec<Value>> {
    let mut system = System::new(spec.clone(), &RunOptions::default())?;
    let values = system.initialize().and_then(|()| {
        let instances = system.instances_mut();
        links.iter().map(|c| instances[c.from.instance].get(spec.var(c.from))).collect()
    });
    system.terminate();
    values
}

/// The `ssd:Connections` (nothing when there are none).
fn connections(spec: &SystemSpec) -> String {
    let mut ssd = String::new();
    if spec.connections.is_empty() {
        return ssd;
    }
    let _ = writeln!(ssd, "    <ssd:Connections>");
    for c in &spec.connections {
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
    ssd
}

/// `ssd:DefaultExperiment`: start, stop, and the step as OSP's annotation (libcosim's).
fn default_experiment(spec: &SystemSpec) -> String {
    let mut ssd = String::new();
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
    ssd
}

/// This master's annotation: what the study has beyond SSP 1.0 (step, algorithm and its error
/// test, order, tolerance, record list and decimation, the case, the inputs that follow signals).
fn cosim_annotation(spec: &SystemSpec, case: &str) -> String {
    let mut ssd = String::new();
    let _ = writeln!(ssd, "  <ssd:Annotations>");
    let _ = writeln!(ssd, "    <ssc:Annotation type=\"{COSIM_TYPE}\">");
    let _ = writeln!(ssd, "      <cosim:Study {}>", study_attributes(spec, case));
    for (name, rtol, atol) in
        spec.adaptive.tolerances.iter().filter(|_| spec.algorithm == Algorithm::Adaptive)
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
    ssd
}

/// The attributes of `cosim:Study`.
fn study_attributes(spec: &SystemSpec, case: &str) -> String {
    let algorithm = spec.algorithm.name();
    let order: Vec<&str> = spec.order.iter().map(|&i| spec.instances[i].name.as_str()).collect();
    let mut attrs = format!(
        "step=\"{}\" algorithm=\"{algorithm}\" order=\"{}\" recordEvery=\"{}\" case=\"{}\"",
        double(spec.step),
        escape(order.join(" ").as_str()),
        spec.record_every,
        escape(case)
    );
    if let Some(t) = spec.tolerance {
        attrs += &format!(" tolerance=\"{}\"", double(t));
    }
    let ad = &spec.adaptive;
    if spec.algorithm == Algorithm::Adaptive {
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
    attrs
}

/// The archive at `out`: the SSD, the .ssv files, the FMUs (stored, not deflated again). Written
/// beside and renamed whole, so a failed write leaves no part behind.
fn write_archive(
    out: &Path,
    ssd: &str,
    ssv_files: &[(String, String)],
    resources: &[(PathBuf, String)],
) -> Result<()> {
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
        for (name, text) in ssv_files {
            z.start_file(name.as_str(), deflated).map_err(zerr)?;
            z.write_all(text.as_bytes()).map_err(io)?;
        }
        for (path, entry) in resources {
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
    Ok(())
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
}
