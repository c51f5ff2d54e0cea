//! An SSP read as a study: [`study_text`] writes the study TOML that runs it (no `Study` here;
//! [`super::load`] parses the text).

use super::xml::{num_attr, parse_xml, Node};
use super::{xml_err, NS_COSIM, NS_SSD, NS_SSV, UNPACKED};
use crate::archive::{self, Limits};
use crate::error::{Error, Result};
use crate::model_description::{Causality, ModelDescription};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use toml::Value as T;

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
    let ssd = read_ssd(path)?;
    let mut warnings = Vec::new();
    let system = ssd
        .root
        .child(NS_SSD, "System")
        .ok_or_else(|| line_err(&ssd, ssd.root.line, "no ssd:System".into()))?;
    let cosim = ssd.root.descendants().into_iter().find(|n| n.ns == NS_COSIM && n.name == "Study").cloned();
    let cosim = cosim.as_ref();
    let components = components(&ssd, system)?;
    let values = parameter_values(&ssd, system, &components, opts, &mut warnings)?;
    let connections = connections(&ssd, system, &components)?;

    let mut study = toml::Table::new();
    study.insert("experiment".into(), T::Table(experiment(&ssd, cosim, opts)?));
    study.insert("fmu".into(), T::Table(fmu_tables(&ssd, &components, values, cosim)?));
    if !connections.is_empty() {
        study.insert("connections".into(), T::Array(connections));
    }
    if let Some(rec) = cosim.and_then(record_table) {
        study.insert("record".into(), T::Table(rec));
    }
    if let Some(out) = &opts.out {
        let out = std::path::absolute(out).unwrap_or(out.clone());
        let mut o = toml::Table::new();
        o.insert("dir".into(), T::String(out.display().to_string()));
        study.insert("output".into(), T::Table(o));
    }
    let text = toml::to_string(&study)
        .map_err(|e| Error::Usage(format!("{}: could not write the study: {e}", ssd.given.display())))?;
    let mut head = format!("# The study of {} (generated by cosim from the SSP)\n", ssd.given.display());
    if ssd.unpacked {
        if let Some(dir) = ssd.file.parent() {
            head += &format!("{UNPACKED}{}\n", dir.display());
        }
    }
    Ok((head + &text, warnings))
}

/// An error at `line` of the SSD the user gave.
fn line_err(ssd: &Ssd, line: usize, message: String) -> Error {
    xml_err(&ssd.given, format!("line {line}: {message}"))
}

/// One FMU component of the system: its name, its FMU, the FMU's model description, and the
/// element (for its parameter bindings).
struct Component<'a> {
    name: String,
    fmu: PathBuf,
    md: ModelDescription,
    node: &'a Node,
}

/// The system's components, in order; anything but an FMU component is refused.
fn components<'a>(ssd: &Ssd, system: &'a Node) -> Result<Vec<Component<'a>>> {
    let mut components: Vec<Component> = Vec::new();
    if let Some(el) = system.child(NS_SSD, "Elements") {
        for c in el.children.iter().filter(|c| c.ns == NS_SSD) {
            let component = component(ssd, c)?;
            if components.iter().any(|k| k.name == component.name) {
                return Err(line_err(ssd, c.line, format!("two components are named `{}`", component.name)));
            }
            components.push(component);
        }
    }
    if components.is_empty() {
        return Err(line_err(ssd, system.line, "the system has no component".into()));
    }
    Ok(components)
}

/// The `ssd:` element `c` of the system's elements as a component, its FMU read.
fn component<'a>(ssd: &Ssd, c: &'a Node) -> Result<Component<'a>> {
    match c.name.as_str() {
        "Component" => {}
        "System" => {
            return Err(line_err(
                ssd,
                c.line,
                format!(
                    "nested system `{}`: nested systems are not supported (flatten them into one)",
                    c.attr("name").unwrap_or("")
                ),
            ))
        }
        other => return Err(line_err(ssd, c.line, format!("ssd:{other} elements are not supported"))),
    }
    let name = c.attr("name").ok_or_else(|| line_err(ssd, c.line, "a component without `name`".into()))?;
    if let Some(t) = c.attr("type").filter(|t| *t != "application/x-fmu-sharedlibrary") {
        return Err(line_err(
            ssd,
            c.line,
            format!("component `{name}` is of type `{t}`: only FMUs are supported"),
        ));
    }
    let src = c
        .attr("source")
        .ok_or_else(|| line_err(ssd, c.line, format!("component `{name}` has no `source`")))?;
    let fmu = local_path(ssd, src, c.line)?;
    if !fmu.is_file() {
        return Err(line_err(ssd, c.line, format!("component `{name}`: no FMU at `{src}`")));
    }
    let xml = archive::read_model_description(&fmu, &Limits::default())?;
    let md = ModelDescription::parse(&xml, &fmu)?;
    Ok(Component { name: name.to_string(), fmu, md, node: c })
}

/// Each component's parameter values: its own bindings, then the system's (`component.variable`),
/// less the names SSP says to ignore (each with a warning).
fn parameter_values(
    ssd: &Ssd,
    system: &Node,
    components: &[Component],
    opts: &ImportOptions,
    warnings: &mut Vec<String>,
) -> Result<Vec<BTreeMap<String, T>>> {
    let mut values: Vec<BTreeMap<String, T>> = vec![BTreeMap::new(); components.len()];
    for (k, c) in components.iter().enumerate() {
        for (n, v) in bindings(ssd, c.node, opts, warnings)? {
            values[k].insert(n, v);
        }
    }
    for (n, v) in bindings(ssd, system, opts, warnings)? {
        // The longest component name that prefixes it (names may contain dots).
        let hit = components
            .iter()
            .enumerate()
            .filter(|(_, c)| n.starts_with(&format!("{}.", c.name)))
            .max_by_key(|(_, c)| c.name.len());
        match hit {
            Some((k, c)) => {
                let var = n[c.name.len() + 1..].to_string();
                values[k].insert(var, v);
            }
            None => warnings.push(format!("system parameter `{n}` names no component: ignored")),
        }
    }
    // SSP: a value whose name matches no variable is ignored; one that cannot be set is too.
    for (k, c) in components.iter().enumerate() {
        values[k].retain(|n, _| match c.md.variable(n) {
            None => {
                warnings.push(format!(
                    "component `{}`: parameter `{n}` matches no variable of the FMU: ignored",
                    c.name
                ));
                false
            }
            Some(v) if !v.settable_before_init() => {
                warnings.push(format!(
                    "component `{}`: `{n}` cannot be set (causality {}): ignored",
                    c.name, v.causality
                ));
                false
            }
            Some(_) => true,
        });
    }
    Ok(values)
}

/// The system's connections as the study's `[from, to]` pairs, output -> input (a connection
/// written input -> output is turned round).
fn connections(ssd: &Ssd, system: &Node, components: &[Component]) -> Result<Vec<T>> {
    let mut connections: Vec<T> = Vec::new();
    let Some(cs) = system.child(NS_SSD, "Connections") else { return Ok(connections) };
    let causality = |e: &str, v: &str| {
        components.iter().find(|c| c.name == e).and_then(|c| c.md.variable(v)).map(|x| x.causality)
    };
    let feeds = |c: Option<Causality>| matches!(c, Some(Causality::Output | Causality::CalculatedParameter));
    for c in cs.all(NS_SSD, "Connection") {
        let (Some(a), Some(b)) = (c.attr("startElement"), c.attr("endElement")) else {
            return Err(line_err(
                ssd,
                c.line,
                "a connection to the system's own connectors: not supported (connect the components directly)"
                    .into(),
            ));
        };
        let (ac, bc) = (c.attr("startConnector").unwrap_or(""), c.attr("endConnector").unwrap_or(""));
        if let Some(t) = c.children.iter().find(|t| t.name.ends_with("Transformation")) {
            return Err(line_err(
                ssd,
                t.line,
                format!("connection `{a}.{ac}` -> `{b}.{bc}`: {} is not supported", t.name),
            ));
        }
        let (from, to) = if !feeds(causality(a, ac)) && feeds(causality(b, bc)) {
            (format!("{b}.{bc}"), format!("{a}.{ac}"))
        } else {
            (format!("{a}.{ac}"), format!("{b}.{bc}"))
        };
        connections.push(T::Array(vec![T::String(from), T::String(to)]));
    }
    Ok(connections)
}

/// `[experiment]`: the time span and step ([`time_grid`]), and from cosim's annotation the
/// tolerance, the algorithm (else Jacobi) with its error test or order.
fn experiment(ssd: &Ssd, cosim: Option<&Node>, opts: &ImportOptions) -> Result<toml::Table> {
    let given = &ssd.given;
    let (start, stop, step) = time_grid(ssd, opts)?;
    let annotated = |k: &str| cosim.and_then(|n| n.attr(k)).map(str::to_string);
    let algorithm = opts.algorithm.clone().or_else(|| annotated("algorithm")).unwrap_or_else(|| {
        // libcosim, fmpy and OMSimulator step a system Jacobi-style.
        "jacobi".to_string()
    });
    let mut experiment = toml::Table::new();
    experiment.insert("start".into(), T::Float(start));
    experiment.insert("stop".into(), T::Float(stop));
    experiment.insert("step".into(), T::Float(step));
    if let Some(t) = cosim.map(|n| num_attr(n, "tolerance", given)).transpose()?.flatten() {
        experiment.insert("tolerance".into(), T::Float(t));
    }
    experiment.insert("algorithm".into(), T::String(algorithm.clone()));
    if algorithm == "adaptive" {
        if let Some(n) = cosim {
            experiment.insert("adaptive".into(), T::Table(adaptive_from(n, given)?));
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
    Ok(experiment)
}

/// Start, stop and step: the command line's, else the SSD's (`ssd:DefaultExperiment`, the step
/// an annotation states); a stop and a step are required.
fn time_grid(ssd: &Ssd, opts: &ImportOptions) -> Result<(f64, f64, f64)> {
    let given = &ssd.given;
    let de = ssd.root.child(NS_SSD, "DefaultExperiment");
    let de_start = match de {
        Some(d) => num_attr(d, "startTime", given)?,
        None => None,
    };
    let de_stop = match de {
        Some(d) => num_attr(d, "stopTime", given)?,
        None => None,
    };
    let start = opts.start.or(de_start).unwrap_or(0.0);
    let stop = opts.stop.or(de_stop).ok_or_else(|| {
        xml_err(given, "the SSP gives no stop time (ssd:DefaultExperiment stopTime): give one with --stop T")
    })?;
    let step = match opts.step {
        Some(h) => h,
        None => stated_step(ssd)?.map(|(h, _)| h).ok_or_else(|| {
            xml_err(
                given,
                "the SSP states no communication step (no cosim:Study or osp:FixedStepAlgorithm annotation, no \
                 FixedStepMaster): give one with `cosim run-ssp FILE --step H`",
            )
        })?,
    };
    Ok((start, stop, step))
}

/// `[fmu.NAME]` of every component: its FMU, its parameter values, and the inputs that follow
/// signals (cosim's annotation).
fn fmu_tables(
    ssd: &Ssd,
    components: &[Component],
    values: Vec<BTreeMap<String, T>>,
    cosim: Option<&Node>,
) -> Result<toml::Table> {
    let mut fmus = toml::Table::new();
    for (c, values) in components.iter().zip(values) {
        let mut f = toml::Table::new();
        f.insert("path".into(), T::String(c.fmu.display().to_string()));
        if !values.is_empty() {
            f.insert("parameters".into(), T::Table(values.into_iter().collect()));
        }
        fmus.insert(c.name.clone(), T::Table(f));
    }
    let Some(n) = cosim else { return Ok(fmus) };
    for i in n.all(NS_COSIM, "Input") {
        let (Some(e), Some(c), Some(s)) = (i.attr("element"), i.attr("connector"), i.attr("signal")) else {
            return Err(line_err(ssd, i.line, "cosim:Input needs element, connector and signal".into()));
        };
        let sig: toml::Table = toml::from_str(&format!("s = {s}"))
            .map_err(|x| line_err(ssd, i.line, format!("cosim:Input signal `{s}`: {}", x.message())))?;
        let Some(T::Table(f)) = fmus.get_mut(e) else {
            return Err(line_err(ssd, i.line, format!("cosim:Input for the unknown component `{e}`")));
        };
        let inputs = f.entry("inputs").or_insert_with(|| T::Table(toml::Table::new()));
        if let T::Table(t) = inputs {
            t.insert(c.to_string(), sig["s"].clone());
        }
    }
    Ok(fmus)
}

/// `[record]` from cosim's annotation: the recorded variables and the decimation, if any.
fn record_table(cosim: &Node) -> Option<toml::Table> {
    let vars: Vec<T> = cosim
        .all(NS_COSIM, "Record")
        .filter_map(|r| r.attr("variable"))
        .map(|v| T::String(v.into()))
        .collect();
    let mut rec = toml::Table::new();
    if !vars.is_empty() {
        rec.insert("variables".into(), T::Array(vars));
    }
    if let Some(e) = cosim.attr("recordEvery").and_then(|e| e.parse::<i64>().ok()) {
        rec.insert("every".into(), T::Integer(e));
    }
    (!rec.is_empty()).then_some(rec)
}

/// `[experiment.adaptive]` from cosim's annotation: the error test's attributes and its
/// per-variable `<cosim:Tolerance>` children.
fn adaptive_from(n: &Node, file: &Path) -> Result<toml::Table> {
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
