//! SSP 1.0 (System Structure and Parameterization): writing an `.ssp` (the FMUs under
//! `resources/`, their connections and parameters in `SystemStructure.ssd`) and reading one into a
//! [`System`] the master runs.
//!
//! What the reader supports: one top-level system of FMU components (`source` inside the archive),
//! connections between them, inline parameter bindings (`ssv:ParameterSet` with Real, Integer,
//! Boolean or String values, applied before initialization as start values) and the
//! `DefaultExperiment` times. It refuses, with a message, what it does not support: nested systems,
//! system-level connectors, external parameter files and parameter mappings. The components are
//! stepped in document order (Gauss–Seidel, see [`super::system`]).

use super::csv::RowSink;
use super::csv::Table;
use super::description::{ModelDescription, VarType};
use super::fmu::TempDir;
use super::system::{
    in_table, simulate_system_to, Component, Connection, Failure, Options, System,
};
use quick_xml::events::Event;
use quick_xml::Reader;
use std::fmt::Write as _;
use std::fs::File;
use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use zip::write::SimpleFileOptions;
use zip::{CompressionMethod, ZipWriter};

/// One FMU component of an SSD to write.
pub struct SspComponent {
    pub name: String,
    /// The FMU's path inside the archive, e.g. `resources/Controller.fmu`.
    pub source: String,
    /// `(connector name, kind ("input"/"output"), type)`.
    pub connectors: Vec<(String, &'static str, VarType)>,
    /// Start values and parameters: `(variable name, value as written in the model description)`.
    pub parameters: Vec<(String, VarType, String)>,
}

fn escape(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

fn type_element(prefix: &str, t: VarType) -> String {
    format!("{prefix}:{}", t.name())
}

/// The text of `SystemStructure.ssd`.
pub fn ssd_xml(
    name: &str,
    components: &[SspComponent],
    connections: &[Connection],
    start_time: f64,
    stop_time: f64,
) -> String {
    let n = escape(name);
    let mut x = String::new();
    x.push_str("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    let _ = writeln!(
        x,
        "<ssd:SystemStructureDescription xmlns:ssd=\"http://ssp-standard.org/SSP1/SystemStructureDescription\" \
         xmlns:ssc=\"http://ssp-standard.org/SSP1/SystemStructureCommon\" \
         xmlns:ssv=\"http://ssp-standard.org/SSP1/SystemStructureParameterValues\" \
         version=\"1.0\" name=\"{n}\" generationTool=\"pendulum-fmu\">"
    );
    let _ = writeln!(x, "  <ssd:System name=\"{n}\">");
    x.push_str("    <ssd:Elements>\n");
    for c in components {
        let _ = writeln!(
            x,
            "      <ssd:Component name=\"{}\" type=\"application/x-fmu-sharedlibrary\" source=\"{}\" implementation=\"CoSimulation\">",
            escape(&c.name),
            escape(&c.source)
        );
        if !c.connectors.is_empty() {
            x.push_str("        <ssd:Connectors>\n");
            for (name, kind, t) in &c.connectors {
                let _ = writeln!(
                    x,
                    "          <ssd:Connector name=\"{}\" kind=\"{kind}\"><{}/></ssd:Connector>",
                    escape(name),
                    type_element("ssc", *t)
                );
            }
            x.push_str("        </ssd:Connectors>\n");
        }
        if !c.parameters.is_empty() {
            x.push_str("        <ssd:ParameterBindings>\n");
            x.push_str("          <ssd:ParameterBinding>\n");
            x.push_str("            <ssd:ParameterValues>\n");
            let _ = writeln!(
                x,
                "              <ssv:ParameterSet version=\"1.0\" name=\"{}\">",
                escape(&format!("{} defaults", c.name))
            );
            x.push_str("                <ssv:Parameters>\n");
            for (name, t, value) in &c.parameters {
                let _ = writeln!(
                    x,
                    "                  <ssv:Parameter name=\"{}\"><{} value=\"{}\"/></ssv:Parameter>",
                    escape(name),
                    type_element("ssv", *t),
                    escape(value)
                );
            }
            x.push_str("                </ssv:Parameters>\n");
            x.push_str("              </ssv:ParameterSet>\n");
            x.push_str("            </ssd:ParameterValues>\n");
            x.push_str("          </ssd:ParameterBinding>\n");
            x.push_str("        </ssd:ParameterBindings>\n");
        }
        x.push_str("      </ssd:Component>\n");
    }
    x.push_str("    </ssd:Elements>\n");
    if !connections.is_empty() {
        x.push_str("    <ssd:Connections>\n");
        for c in connections {
            let _ = writeln!(
                x,
                "      <ssd:Connection startElement=\"{}\" startConnector=\"{}\" endElement=\"{}\" endConnector=\"{}\"/>",
                escape(&c.from.0),
                escape(&c.from.1),
                escape(&c.to.0),
                escape(&c.to.1)
            );
        }
        x.push_str("    </ssd:Connections>\n");
    }
    x.push_str("  </ssd:System>\n");
    let _ = writeln!(
        x,
        "  <ssd:DefaultExperiment startTime=\"{start_time}\" stopTime=\"{stop_time}\"/>"
    );
    x.push_str("</ssd:SystemStructureDescription>\n");
    x
}

/// The model description inside a `.fmu`, read without loading its binary.
pub fn read_model_description(fmu: &Path) -> Result<ModelDescription, String> {
    let shown = fmu.display();
    let file = File::open(fmu).map_err(|e| format!("cannot open {shown}: {e}"))?;
    let mut archive = zip::ZipArchive::new(file)
        .map_err(|e| format!("{shown} cannot be read as a ZIP archive ({e})"))?;
    let mut entry = archive
        .by_name("modelDescription.xml")
        .map_err(|_| format!("{shown} has no modelDescription.xml"))?;
    let mut xml = String::new();
    entry
        .read_to_string(&mut xml)
        .map_err(|e| format!("cannot read modelDescription.xml of {shown}: {e}"))?;
    ModelDescription::parse(&xml).map_err(|e| format!("{shown}: {e}"))
}

impl SspComponent {
    /// The component `name` of the FMU at `source` inside the archive, described by `md`: its
    /// inputs and outputs as connectors, every parameter at its start value.
    pub fn at_defaults(name: &str, source: &str, md: &ModelDescription) -> SspComponent {
        let connectors = md
            .variables
            .iter()
            .filter_map(|v| match v.causality.as_str() {
                "input" => Some((v.name.clone(), "input", v.var_type)),
                "output" => Some((v.name.clone(), "output", v.var_type)),
                _ => None,
            })
            .collect();
        let parameters = md
            .variables
            .iter()
            .filter(|v| v.causality == "parameter")
            .filter_map(|v| v.start.clone().map(|s| (v.name.clone(), v.var_type, s)))
            .collect();
        SspComponent {
            name: name.into(),
            source: source.into(),
            connectors,
            parameters,
        }
    }
}

/// Writes the SSP archive `path`: `SystemStructure.ssd` (the text `ssd`, see [`ssd_xml`]) and
/// each `(name inside the archive, file)` of `resources`, stored as it is.
pub fn write_archive(
    path: &Path,
    ssd: &str,
    resources: &[(String, PathBuf)],
) -> Result<(), String> {
    let io = |e: std::io::Error| format!("cannot write {}: {e}", path.display());
    let mut zip = ZipWriter::new(File::create(path).map_err(io)?);
    let deflated = SimpleFileOptions::default()
        .compression_method(CompressionMethod::Deflated)
        .large_file(false)
        .unix_permissions(0o644);
    let stored = deflated.compression_method(CompressionMethod::Stored);
    zip.start_file("SystemStructure.ssd", deflated)
        .map_err(|e| e.to_string())?;
    zip.write_all(ssd.as_bytes()).map_err(io)?;
    for (name, file) in resources {
        let bytes =
            std::fs::read(file).map_err(|e| format!("cannot read {}: {e}", file.display()))?;
        zip.start_file(name.as_str(), stored)
            .map_err(|e| e.to_string())?;
        zip.write_all(&bytes).map_err(io)?;
    }
    zip.finish().map_err(|e| e.to_string())?;
    Ok(())
}

// ---------------------------------------------------------------------------------------------
// Reading.

/// An SSP read for the master: the system (FMU paths inside the unpacked archive), the start
/// values of its parameter bindings (qualified names) and its default experiment.
pub struct Ssp {
    pub system: System,
    pub start_values: Vec<(String, String)>,
    pub start_time: Option<f64>,
    pub stop_time: Option<f64>,
    _dir: TempDir,
}

fn local(name: &[u8]) -> &[u8] {
    match name.iter().rposition(|&b| b == b':') {
        Some(i) => &name[i + 1..],
        None => name,
    }
}

/// Parses `SystemStructure.ssd`; component sources stay relative.
fn parse_ssd(xml: &str) -> Result<ParsedSsd, String> {
    let mut reader = Reader::from_str(xml);
    let mut out = ParsedSsd::default();
    let mut depth_system = 0usize;
    let mut component: Option<String> = None;
    let mut in_binding = false;
    let mut parameter: Option<String> = None;
    let mut root = false;
    loop {
        let event = reader
            .read_event()
            .map_err(|e| format!("SystemStructure.ssd is not well-formed XML: {e}"))?;
        let (e, empty) = match &event {
            Event::Eof => break,
            Event::Start(e) => (e.clone(), false),
            Event::Empty(e) => (e.clone(), true),
            Event::End(e) => {
                match local(e.name().as_ref()) {
                    b"System" => depth_system = depth_system.saturating_sub(1),
                    b"Component" => component = None,
                    b"ParameterBinding" => in_binding = false,
                    b"Parameter" => parameter = None,
                    _ => {}
                }
                continue;
            }
            _ => continue,
        };
        let mut attrs = Vec::new();
        for a in e.attributes() {
            let a = a.map_err(|err| format!("SystemStructure.ssd: bad attribute: {err}"))?;
            let key = String::from_utf8_lossy(local(a.key.as_ref())).into_owned();
            let value = a
                .unescape_value()
                .map_err(|err| format!("SystemStructure.ssd: bad attribute {key}: {err}"))?
                .into_owned();
            attrs.push((key, value));
        }
        let get = |k: &str| attrs.iter().find(|(a, _)| a == k).map(|(_, v)| v.clone());
        match local(e.name().as_ref()) {
            b"SystemStructureDescription" => {
                root = true;
                if let Some(v) = get("version") {
                    if !v.starts_with("1.") {
                        return Err(format!("SSP version {v} is not supported (1.0 is)"));
                    }
                }
            }
            b"System" => {
                if depth_system > 0 {
                    return Err("nested systems are not supported".into());
                }
                if !empty {
                    depth_system += 1;
                }
            }
            b"Component" => {
                let name = get("name").ok_or("a Component has no name")?;
                let source =
                    get("source").ok_or_else(|| format!("Component {name} has no source"))?;
                if let Some(t) = get("type") {
                    if t != "application/x-fmu-sharedlibrary" {
                        return Err(format!(
                            "Component {name}: type {t} is not supported (FMUs are)"
                        ));
                    }
                }
                out.components.push((name.clone(), source));
                if !empty {
                    component = Some(name);
                }
            }
            b"Connector" if component.is_none() && depth_system > 0 => {
                return Err("system-level connectors are not supported".into());
            }
            b"ParameterBinding" => {
                if get("source").is_some_and(|s| !s.is_empty()) {
                    return Err("parameter bindings with an external source are not supported (inline ParameterValues are)".into());
                }
                if component.is_none() {
                    return Err("system-level parameter bindings are not supported".into());
                }
                in_binding = !empty;
            }
            b"ParameterMapping" => return Err("parameter mappings are not supported".into()),
            b"Parameter" if in_binding => parameter = get("name"),
            b"Real" | b"Integer" | b"Boolean" | b"String" | b"Enumeration"
                if in_binding && parameter.is_some() =>
            {
                let (Some(c), Some(p)) = (&component, &parameter) else {
                    continue;
                };
                let value =
                    get("value").ok_or_else(|| format!("parameter {c}.{p} has no value"))?;
                out.start_values.push((format!("{c}.{p}"), value));
            }
            b"Connection" => {
                let (Some(se), Some(sc), Some(ee), Some(ec)) = (
                    get("startElement"),
                    get("startConnector"),
                    get("endElement"),
                    get("endConnector"),
                ) else {
                    return Err("connections to system-level connectors are not supported".into());
                };
                out.connections.push(Connection {
                    from: (se, sc),
                    to: (ee, ec),
                });
            }
            b"DefaultExperiment" => {
                let number = |k: &str| -> Result<Option<f64>, String> {
                    get(k)
                        .map(|v| {
                            v.trim().parse::<f64>().map_err(|_| {
                                format!("DefaultExperiment {k}=\"{v}\" is not a number")
                            })
                        })
                        .transpose()
                };
                out.start_time = number("startTime")?;
                out.stop_time = number("stopTime")?;
            }
            _ => {}
        }
    }
    if !root {
        return Err("SystemStructure.ssd has no SystemStructureDescription element".into());
    }
    if out.components.is_empty() {
        return Err("the system has no component".into());
    }
    Ok(out)
}

/// `SystemStructure.ssd` as parsed, the component sources still relative.
#[derive(Debug, Default)]
struct ParsedSsd {
    components: Vec<(String, String)>,
    connections: Vec<Connection>,
    start_values: Vec<(String, String)>,
    start_time: Option<f64>,
    stop_time: Option<f64>,
}

impl Ssp {
    /// Unpacks `path` and reads its `SystemStructure.ssd`.
    pub fn read(path: &Path) -> Result<Ssp, String> {
        let shown = path.display();
        if !path.is_file() {
            return Err(format!("{shown} does not exist"));
        }
        let file = File::open(path).map_err(|e| format!("cannot open {shown}: {e}"))?;
        let mut archive = zip::ZipArchive::new(file).map_err(|e| {
            format!("{shown} is not an SSP: it cannot be read as a ZIP archive ({e})")
        })?;
        if archive.index_for_name("SystemStructure.ssd").is_none() {
            return Err(format!(
                "{shown} is not an SSP: the archive has no SystemStructure.ssd at its root"
            ));
        }
        let dir = TempDir::new("ssp")?;
        archive
            .extract(dir.path())
            .map_err(|e| format!("cannot unpack {shown}: {e}"))?;
        let xml = std::fs::read_to_string(dir.path().join("SystemStructure.ssd"))
            .map_err(|e| format!("cannot read SystemStructure.ssd of {shown}: {e}"))?;
        let parsed = parse_ssd(&xml).map_err(|e| format!("{shown}: {e}"))?;
        let mut components = Vec::new();
        for (name, source) in parsed.components {
            let relative = Path::new(&source);
            if source.contains("://")
                || relative.is_absolute()
                || relative
                    .components()
                    .any(|c| matches!(c, std::path::Component::ParentDir))
            {
                return Err(format!(
                    "{shown}: component {name}: source \"{source}\" must be a path inside the SSP"
                ));
            }
            components.push(Component {
                name,
                path: dir.path().join(relative),
            });
        }
        Ok(Ssp {
            system: System {
                components,
                connections: parsed.connections,
            },
            start_values: parsed.start_values,
            start_time: parsed.start_time,
            stop_time: parsed.stop_time,
            _dir: dir,
        })
    }
}

/// Runs an SSP: its parameter bindings first, then `options.start_values` (which thus win); its
/// DefaultExperiment unless `options` gives the times; the step from `options` or the first
/// component's DefaultExperiment.
pub fn simulate_ssp(path: &Path, options: &Options) -> Result<Table, Failure> {
    in_table(|table| simulate_ssp_to(path, options, table))
}

/// [`simulate_ssp`], each row handed to `sink` as it is computed.
pub fn simulate_ssp_to(
    path: &Path,
    options: &Options,
    sink: &mut dyn RowSink,
) -> Result<(), String> {
    let ssp = Ssp::read(path)?;
    let mut o = options.clone();
    o.start_values = ssp.start_values.clone();
    o.start_values.extend(options.start_values.iter().cloned());
    o.start_time = options.start_time.or(ssp.start_time);
    o.stop_time = options.stop_time.or(ssp.stop_time);
    simulate_system_to(&ssp.system, &o, sink)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_written_ssd_reads_back() {
        let components = [
            SspComponent {
                name: "a".into(),
                source: "resources/A.fmu".into(),
                connectors: vec![("y".into(), "output", VarType::Real)],
                parameters: vec![("k".into(), VarType::Real, "2.5".into())],
            },
            SspComponent {
                name: "b".into(),
                source: "resources/B.fmu".into(),
                connectors: vec![("u".into(), "input", VarType::Real)],
                parameters: vec![("n".into(), VarType::Integer, "3".into())],
            },
        ];
        let connections = [Connection::parse("a.y=b.u").expect("connection")];
        let xml = ssd_xml("S&T", &components, &connections, 0.0, 4.0);
        let back = parse_ssd(&xml).expect("parses");
        assert_eq!(
            back.components,
            vec![
                ("a".to_string(), "resources/A.fmu".to_string()),
                ("b".to_string(), "resources/B.fmu".to_string())
            ]
        );
        assert_eq!(back.connections, connections.to_vec());
        assert_eq!(
            back.start_values,
            vec![
                ("a.k".to_string(), "2.5".to_string()),
                ("b.n".to_string(), "3".to_string())
            ]
        );
        assert_eq!((back.start_time, back.stop_time), (Some(0.0), Some(4.0)));
    }

    #[test]
    fn unsupported_structures_are_refused() {
        let nested = r#"<ssd:SystemStructureDescription xmlns:ssd="x" version="1.0" name="n">
            <ssd:System name="a"><ssd:Elements><ssd:System name="b"/></ssd:Elements></ssd:System>
            </ssd:SystemStructureDescription>"#;
        assert!(parse_ssd(nested).expect_err("nested").contains("nested"));
        let external = r#"<ssd:SystemStructureDescription xmlns:ssd="x" version="1.0" name="n">
            <ssd:System name="a"><ssd:Elements><ssd:Component name="c" source="c.fmu">
            <ssd:ParameterBindings><ssd:ParameterBinding source="p.ssv"/></ssd:ParameterBindings>
            </ssd:Component></ssd:Elements></ssd:System></ssd:SystemStructureDescription>"#;
        assert!(parse_ssd(external)
            .expect_err("external")
            .contains("external"));
        assert!(parse_ssd("<a/>").is_err());
    }
}
