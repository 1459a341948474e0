//! The parts of an FMI 2.0 `modelDescription.xml` a Co-Simulation master needs: the model
//! identifier, the GUID, the default experiment and the scalar variables (name, value reference,
//! type, causality, variability, start value).

use quick_xml::events::{BytesStart, Event};
use quick_xml::Reader;

/// The base type of a scalar variable.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum VarType {
    Real,
    Integer,
    Boolean,
    String,
    Enumeration,
}

impl VarType {
    pub fn name(self) -> &'static str {
        match self {
            VarType::Real => "Real",
            VarType::Integer => "Integer",
            VarType::Boolean => "Boolean",
            VarType::String => "String",
            VarType::Enumeration => "Enumeration",
        }
    }
}

/// One `ScalarVariable`.
#[derive(Clone, Debug, PartialEq)]
pub struct Variable {
    pub name: String,
    pub value_reference: u32,
    pub var_type: VarType,
    /// `parameter`, `calculatedParameter`, `input`, `output`, `local`, `independent` (default `local`).
    pub causality: String,
    /// `constant`, `fixed`, `tunable`, `discrete`, `continuous` (default `continuous`).
    pub variability: String,
    pub initial: Option<String>,
    pub start: Option<String>,
}

/// The `DefaultExperiment` element (every attribute optional).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DefaultExperiment {
    pub start_time: Option<f64>,
    pub stop_time: Option<f64>,
    pub step_size: Option<f64>,
}

/// What the master reads from `modelDescription.xml`.
#[derive(Clone, Debug, PartialEq)]
pub struct ModelDescription {
    pub fmi_version: String,
    pub model_name: String,
    pub guid: String,
    /// The `modelIdentifier` of the `CoSimulation` element.
    pub model_identifier: String,
    pub can_handle_variable_step_size: bool,
    pub default_experiment: DefaultExperiment,
    pub variables: Vec<Variable>,
}

impl ModelDescription {
    /// The variable called `name`.
    pub fn variable(&self, name: &str) -> Option<&Variable> {
        self.variables.iter().find(|v| v.name == name)
    }

    /// The variables with causality `output`, in the order of the model description.
    pub fn outputs(&self) -> impl Iterator<Item = &Variable> {
        self.variables.iter().filter(|v| v.causality == "output")
    }

    /// Parses the text of a `modelDescription.xml`.
    pub fn parse(xml: &str) -> Result<ModelDescription, String> {
        let mut reader = Reader::from_str(xml);
        let mut root_seen = false;
        let mut fmi_version = None;
        let mut model_name = String::new();
        let mut guid = None;
        let mut model_identifier = None;
        let mut can_handle_variable_step_size = false;
        let mut default_experiment = DefaultExperiment::default();
        let mut variables = Vec::new();
        // The ScalarVariable being read (its attributes; the type element comes as a child).
        let mut current: Option<Variable> = None;
        let mut current_typed = false;
        loop {
            let event = reader
                .read_event()
                .map_err(|e| format!("modelDescription.xml is not well-formed XML: {e}"))?;
            match event {
                Event::Eof => break,
                Event::Start(ref e) | Event::Empty(ref e) => {
                    let is_empty = matches!(event, Event::Empty(_));
                    let attrs = attributes(e)?;
                    let get =
                        |key: &str| attrs.iter().find(|(k, _)| k == key).map(|(_, v)| v.clone());
                    match e.name().as_ref() {
                        b"fmiModelDescription" => {
                            root_seen = true;
                            fmi_version = get("fmiVersion");
                            model_name = get("modelName").unwrap_or_default();
                            guid = get("guid");
                        }
                        b"CoSimulation" => {
                            model_identifier = get("modelIdentifier");
                            can_handle_variable_step_size =
                                get("canHandleVariableCommunicationStepSize")
                                    .is_some_and(|v| v == "true" || v == "1");
                        }
                        b"DefaultExperiment" => {
                            let number = |key: &str| -> Result<Option<f64>, String> {
                                get(key)
                                    .map(|v| {
                                        v.trim().parse::<f64>().map_err(|_| {
                                            format!(
                                                "DefaultExperiment {key}=\"{v}\" is not a number"
                                            )
                                        })
                                    })
                                    .transpose()
                            };
                            default_experiment = DefaultExperiment {
                                start_time: number("startTime")?,
                                stop_time: number("stopTime")?,
                                step_size: number("stepSize")?,
                            };
                        }
                        b"ScalarVariable" => {
                            let name = get("name").ok_or("a ScalarVariable has no name")?;
                            let vr = get("valueReference").ok_or_else(|| {
                                format!("ScalarVariable {name} has no valueReference")
                            })?;
                            let value_reference = vr.trim().parse::<u32>().map_err(|_| {
                                format!("ScalarVariable {name}: valueReference=\"{vr}\" is not an unsigned integer")
                            })?;
                            let variable = Variable {
                                name,
                                value_reference,
                                var_type: VarType::Real,
                                causality: get("causality").unwrap_or_else(|| "local".into()),
                                variability: get("variability")
                                    .unwrap_or_else(|| "continuous".into()),
                                initial: get("initial"),
                                start: None,
                            };
                            if is_empty {
                                return Err(format!(
                                    "ScalarVariable {} has no type element (Real, Integer, ...)",
                                    variable.name
                                ));
                            }
                            current = Some(variable);
                            current_typed = false;
                        }
                        name @ (b"Real" | b"Integer" | b"Boolean" | b"String" | b"Enumeration") => {
                            if let Some(variable) = current.as_mut() {
                                if !current_typed {
                                    variable.var_type = match name {
                                        b"Real" => VarType::Real,
                                        b"Integer" => VarType::Integer,
                                        b"Boolean" => VarType::Boolean,
                                        b"String" => VarType::String,
                                        _ => VarType::Enumeration,
                                    };
                                    variable.start = get("start");
                                    current_typed = true;
                                }
                            }
                        }
                        _ => {}
                    }
                }
                Event::End(ref e) if e.name().as_ref() == b"ScalarVariable" => {
                    if let Some(variable) = current.take() {
                        if !current_typed {
                            return Err(format!(
                                "ScalarVariable {} has no type element (Real, Integer, ...)",
                                variable.name
                            ));
                        }
                        variables.push(variable);
                    }
                }
                _ => {}
            }
        }
        if !root_seen {
            return Err("modelDescription.xml has no fmiModelDescription element".into());
        }
        let fmi_version = fmi_version.ok_or("modelDescription.xml has no fmiVersion")?;
        if !fmi_version.starts_with("2.") {
            return Err(format!(
                "the FMU is FMI {fmi_version}; this master runs FMI 2.0 FMUs only"
            ));
        }
        let model_identifier = model_identifier.ok_or(
            "the FMU does not support Co-Simulation (its model description has no CoSimulation element)",
        )?;
        if model_identifier.is_empty()
            || !model_identifier
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_')
        {
            return Err(format!(
                "the modelIdentifier \"{model_identifier}\" is not a valid C identifier"
            ));
        }
        Ok(ModelDescription {
            fmi_version,
            model_name,
            guid: guid.ok_or("modelDescription.xml has no guid")?,
            model_identifier,
            can_handle_variable_step_size,
            default_experiment,
            variables,
        })
    }
}

fn attributes(e: &BytesStart) -> Result<Vec<(String, String)>, String> {
    e.attributes()
        .map(|a| {
            let a = a.map_err(|err| format!("modelDescription.xml: bad attribute: {err}"))?;
            let key = String::from_utf8_lossy(a.key.as_ref()).into_owned();
            let value = a
                .unescape_value()
                .map_err(|err| format!("modelDescription.xml: bad attribute {key}: {err}"))?
                .into_owned();
            Ok((key, value))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    const XML: &str = r#"<?xml version="1.0"?>
<fmiModelDescription fmiVersion="2.0" modelName="M" guid="{123}">
  <CoSimulation modelIdentifier="M_1" canHandleVariableCommunicationStepSize="true"/>
  <DefaultExperiment stopTime="3" stepSize="0.5"/>
  <ModelVariables>
    <ScalarVariable name="a&amp;b" valueReference="4" causality="output"><Real start="1.5"/></ScalarVariable>
    <ScalarVariable name="n" valueReference="1" causality="parameter" variability="fixed"><Integer start="3"/></ScalarVariable>
    <ScalarVariable name="flag" valueReference="2"><Boolean/></ScalarVariable>
  </ModelVariables>
</fmiModelDescription>"#;

    #[test]
    fn parses_the_variables_and_the_experiment() {
        let md = ModelDescription::parse(XML).expect("parses");
        assert_eq!(md.model_identifier, "M_1");
        assert_eq!(md.guid, "{123}");
        assert!(md.can_handle_variable_step_size);
        assert_eq!(md.default_experiment.stop_time, Some(3.0));
        assert_eq!(md.default_experiment.start_time, None);
        assert_eq!(md.variables.len(), 3);
        assert_eq!(md.variables[0].name, "a&b");
        assert_eq!(md.variables[0].value_reference, 4);
        assert_eq!(md.variables[0].start.as_deref(), Some("1.5"));
        assert_eq!(md.variables[1].var_type, VarType::Integer);
        assert_eq!(md.variables[2].var_type, VarType::Boolean);
        assert_eq!(md.variables[2].causality, "local");
        assert_eq!(md.outputs().count(), 1);
    }

    #[test]
    fn refuses_what_it_cannot_run() {
        let me = XML.replace(
            r#"<CoSimulation modelIdentifier="M_1" canHandleVariableCommunicationStepSize="true"/>"#,
            r#"<ModelExchange modelIdentifier="M_1"/>"#,
        );
        let err = ModelDescription::parse(&me).expect_err("model exchange only");
        assert!(err.contains("Co-Simulation"), "{err}");
        let fmi3 = XML.replace(r#"fmiVersion="2.0""#, r#"fmiVersion="3.0""#);
        assert!(ModelDescription::parse(&fmi3)
            .expect_err("fmi3")
            .contains("FMI 3.0"));
        assert!(ModelDescription::parse("<a><b></a>").is_err());
        assert!(ModelDescription::parse("<html/>").is_err());
    }
}
