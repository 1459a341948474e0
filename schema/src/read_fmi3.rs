//! Reading an FMI 3.0 `modelDescription.xml` into the same [`ModelDescription`] the FMI 2.0
//! parser fills, so that one master, one set of checks and a writer of either standard share the
//! values (see the crate's documentation):
//!
//! - `instantiationToken` is held as [`ModelDescription::guid`] (the FMI 2.0 GUID and the FMI 3.0
//!   token of a model are the same string);
//! - `Float64`, `Int32`, `Boolean`, `String` and `Enumeration` variables are
//!   [`VarType::Real`], `Integer`, `Boolean`, `String`, `Enumeration`;
//! - value references in `derivative` and in the `ModelStructure` (`valueReference`,
//!   `dependencies`) become the 1-based variable indices FMI 2.0 uses;
//! - `needsCompletedIntegratorStep` is held negated, as `completedIntegratorStepNotNeeded`; the
//!   renamed capabilities (`canGetAndSetFMUState`, `providesDirectionalDerivatives`, ...) fill the
//!   fields of their FMI 2.0 counterparts; the `EventIndicator` elements are counted in
//!   [`ModelDescription::number_of_event_indicators`]; `canNotUseMemoryManagementFunctions` is
//!   `true` (FMI 3.0 has no memory callbacks), `canInterpolateInputs` and
//!   `canRunAsynchronuously`, which FMI 3.0 dropped, `false`.
//!
//! What these types cannot hold is refused with a [`ReadError::Unsupported`] that names the
//! element: clocks, arrays, `Binary` and the other sized types (`Float32`, `Int8`, ...),
//! structural parameters.

use crate::parse::{
    parse_bool, type_attributes, walk, Attributes, Pass, Result as ParseResult, Walk,
};
use crate::*;
use quick_xml::events::Event;
use quick_xml::Reader;
use std::collections::HashMap;

/// A part of FMI 3.0 the description types (and so the master) do not hold.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Unsupported {
    /// A `Clock` variable, a clocked variable (`clocks`) or a `ClockedState`.
    Clock,
    /// An array variable (a `Dimension` element).
    Array,
    /// A `Binary` variable.
    Binary,
    /// A variable of causality `structuralParameter`.
    StructuralParameter,
    /// A variable of a type other than Float64, Int32, Boolean, String, Enumeration.
    OtherType,
}

impl Unsupported {
    fn reason(self) -> &'static str {
        match self {
            Unsupported::Clock => "clocks are not supported",
            Unsupported::Array => "arrays (Dimension) are not supported, only scalar variables",
            Unsupported::Binary => "Binary variables are not supported",
            Unsupported::StructuralParameter => "structural parameters are not supported",
            Unsupported::OtherType => {
                "only Float64, Int32, Boolean, String and Enumeration variables are supported"
            }
        }
    }
}

/// Why an FMI 3.0 description could not be read.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum ReadError {
    /// Not a description: bad XML, a missing or malformed attribute.
    Parse(ParseError),
    /// A description using what these types cannot hold: the element (and the variable's name).
    Unsupported {
        element: String,
        name: Option<String>,
        what: Unsupported,
    },
}

impl std::fmt::Display for ReadError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ReadError::Parse(e) => e.fmt(f),
            ReadError::Unsupported {
                element,
                name: Some(name),
                what,
            } => write!(f, "{element} \"{name}\": {}", what.reason()),
            ReadError::Unsupported {
                element,
                name: None,
                what,
            } => write!(f, "{element}: {}", what.reason()),
        }
    }
}

impl std::error::Error for ReadError {}

impl From<ParseError> for ReadError {
    fn from(e: ParseError) -> Self {
        ReadError::Parse(e)
    }
}

impl From<String> for ReadError {
    fn from(message: String) -> Self {
        ReadError::Parse(message.into())
    }
}

impl From<&str> for ReadError {
    fn from(message: &str) -> Self {
        ReadError::Parse(message.into())
    }
}

type Result<T> = std::result::Result<T, ReadError>;

impl ModelDescription {
    /// Parses the text of an FMI 3.0 `modelDescription.xml` (unknown elements and vendor
    /// annotations other than this project's are passed over).
    pub fn parse_fmi3(xml: &str) -> Result<ModelDescription> {
        model_description(xml)
    }
}

/// The `fmiVersion` attribute of a description's root element (`2.0`, `3.0`, ...), read before
/// choosing the parser.
pub fn fmi_version(xml: &str) -> std::result::Result<String, ParseError> {
    let mut reader = Reader::from_str(xml);
    loop {
        let event = reader
            .read_event()
            .map_err(|e| format!("modelDescription.xml is not well-formed XML: {e}"))?;
        match event {
            Event::Start(e) | Event::Empty(e) => {
                let a = Attributes::of(&e)?;
                if e.name().as_ref() != b"fmiModelDescription" {
                    break;
                }
                return Ok(a
                    .text("fmiVersion")
                    .ok_or("modelDescription.xml has no fmiVersion")?);
            }
            Event::Eof => break,
            _ => {}
        }
    }
    Err("modelDescription.xml has no fmiModelDescription element".into())
}

/// The FMI 3.0 variable elements and the type each is read as.
fn variable_type(element: &[u8]) -> Option<VarType> {
    Some(match element {
        b"Float64" => VarType::Real,
        b"Int32" => VarType::Integer,
        b"Boolean" => VarType::Boolean,
        b"String" => VarType::String,
        b"Enumeration" => VarType::Enumeration,
        _ => return None,
    })
}

/// The other variable elements of FMI 3.0, refused.
fn refused_variable(element: &[u8]) -> Option<Unsupported> {
    Some(match element {
        b"Clock" => Unsupported::Clock,
        b"Binary" => Unsupported::Binary,
        b"Float32" | b"Int8" | b"UInt8" | b"Int16" | b"UInt16" | b"UInt32" | b"Int64"
        | b"UInt64" => Unsupported::OtherType,
        _ => return None,
    })
}

/// The `TypeDefinitions` elements read (the others are passed over: a variable of such a type
/// is refused by its own element).
fn type_definition(element: &[u8]) -> Option<VarType> {
    Some(match element {
        b"Float64Type" => VarType::Real,
        b"Int32Type" => VarType::Integer,
        b"BooleanType" => VarType::Boolean,
        b"StringType" => VarType::String,
        b"EnumerationType" => VarType::Enumeration,
        _ => return None,
    })
}

/// The state of the pass: value references stay as read until [`Reading::finish`] turns them
/// into indices.
#[derive(Default)]
struct Reading {
    walk: Walk,
    /// The variable being read (its `derivative` still a value reference).
    variable: Option<ScalarVariable>,
}

fn model_description(xml: &str) -> Result<ModelDescription> {
    let mut reading = Reading::default();
    walk(xml, &mut reading)?;
    reading.finish()
}

/// An [`Unsupported`] error for element `element` of the variable (or item) `name`.
fn unsupported(element: &[u8], name: Option<String>, what: Unsupported) -> ReadError {
    ReadError::Unsupported {
        element: String::from_utf8_lossy(element).into_owned(),
        name,
        what,
    }
}

impl Pass for Reading {
    type Error = ReadError;
    const TOKEN: &'static str = "instantiationToken";

    fn walk(&mut self) -> &mut Walk {
        &mut self.walk
    }

    fn start(&mut self, parent: &[u8], name: &[u8], a: &Attributes) -> Result<()> {
        let d = &mut self.walk.description;
        match (parent, name) {
            (b"fmiModelDescription", b"ModelExchange") => {
                d.model_exchange = Some(ModelExchange {
                    interface: interface(a)?,
                    completed_integrator_step_not_needed: !a
                        .flag("needsCompletedIntegratorStep")?,
                    provides_evaluate_discrete_states: a.flag("providesEvaluateDiscreteStates")?,
                });
            }
            (b"fmiModelDescription", b"CoSimulation") => d.co_simulation = Some(co_simulation(a)?),
            (b"fmiModelDescription", b"ScheduledExecution") => d.scheduled_execution = true,
            (b"TypeDefinitions", kind) => {
                if let Some(var_type) = type_definition(kind) {
                    d.type_definitions.push(SimpleType {
                        name: a.required("name")?,
                        description: a.text("description"),
                        var_type,
                        attributes: type_attributes(a)?,
                        items: Vec::new(),
                    });
                }
            }
            (b"ModelVariables", kind) => self.variable = Some(variable(kind, a)?),
            (_, b"Dimension") if self.variable.is_some() => {
                let name = self.variable.as_ref().map(|v| v.name.clone());
                return Err(unsupported(parent, name, Unsupported::Array));
            }
            (b"String", b"Start") => {
                if let Some(v) = self.variable.as_mut() {
                    v.start = Some(a.required("value")?);
                }
            }
            (b"ModelStructure", b"ClockedState") => {
                return Err(unsupported(name, None, Unsupported::Clock))
            }
            (b"ModelStructure", kind) => {
                let s = &mut d.model_structure;
                let list = match kind {
                    b"Output" => &mut s.outputs,
                    b"ContinuousStateDerivative" => &mut s.derivatives,
                    b"InitialUnknown" => &mut s.initial_unknowns,
                    b"EventIndicator" => &mut s.event_indicators,
                    _ => return Ok(()),
                };
                list.push(unknown(a)?);
            }
            _ => {}
        }
        Ok(())
    }

    fn end(&mut self, name: &[u8]) -> Result<()> {
        if self.walk.parent() == b"ModelVariables" && variable_type(name).is_some() {
            if let Some(variable) = self.variable.take() {
                self.walk.description.variables.push(variable);
            }
        }
        Ok(())
    }
}

impl Reading {
    /// The description with value references turned into 1-based indices.
    fn finish(self) -> Result<ModelDescription> {
        let mut d = self.walk.finish()?;
        let mut index_of = HashMap::new();
        for (i, v) in d.variables.iter().enumerate() {
            if index_of.insert(v.value_reference, i + 1).is_some() {
                return Err(format!(
                    "two variables have valueReference {} ({} is the second)",
                    v.value_reference, v.name
                )
                .into());
            }
        }
        let index = |vr: usize, what: &str| -> Result<usize> {
            u32::try_from(vr)
                .ok()
                .and_then(|vr| index_of.get(&vr).copied())
                .ok_or_else(|| {
                    format!("{what} names valueReference {vr}, which no variable has").into()
                })
        };
        for v in &mut d.variables {
            if let Some(vr) = v.derivative {
                v.derivative = Some(index(vr, &format!("the derivative of {}", v.name))?);
            }
        }
        let s = &mut d.model_structure;
        for (element, list) in [
            ("Output", &mut s.outputs),
            ("ContinuousStateDerivative", &mut s.derivatives),
            ("InitialUnknown", &mut s.initial_unknowns),
            ("EventIndicator", &mut s.event_indicators),
        ] {
            for u in list.iter_mut() {
                u.index = index(u.index, element)?;
                if let Some(deps) = u.dependencies.as_mut() {
                    for dep in deps.iter_mut() {
                        *dep = index(*dep, &format!("{element} dependencies"))?;
                    }
                }
            }
        }
        d.number_of_event_indicators = d.model_structure.event_indicators.len();
        Ok(d)
    }
}

fn interface(a: &Attributes) -> ParseResult<Interface> {
    Ok(Interface {
        model_identifier: a.required("modelIdentifier")?,
        needs_execution_tool: a.flag("needsExecutionTool")?,
        can_be_instantiated_only_once_per_process: a.flag("canBeInstantiatedOnlyOncePerProcess")?,
        // FMI 3.0 gives an FMU no memory callbacks: it never uses the importer's.
        can_not_use_memory_management_functions: true,
        can_get_and_set_fmu_state: a.flag("canGetAndSetFMUState")?,
        can_serialize_fmu_state: a.flag("canSerializeFMUState")?,
        provides_directional_derivative: a.flag("providesDirectionalDerivatives")?,
        provides_adjoint_derivatives: a.flag("providesAdjointDerivatives")?,
        provides_per_element_dependencies: a.flag("providesPerElementDependencies")?,
    })
}

fn co_simulation(a: &Attributes) -> ParseResult<CoSimulation> {
    Ok(CoSimulation {
        interface: interface(a)?,
        can_handle_variable_communication_step_size: a
            .flag("canHandleVariableCommunicationStepSize")?,
        can_interpolate_inputs: false,
        max_output_derivative_order: a.integer("maxOutputDerivativeOrder")?.unwrap_or(0),
        can_run_asynchronously: false,
        has_event_mode: a.flag("hasEventMode")?,
        provides_intermediate_update: a.flag("providesIntermediateUpdate")?,
        might_return_early_from_do_step: a.flag("mightReturnEarlyFromDoStep")?,
        can_return_early_after_intermediate_update: a
            .flag("canReturnEarlyAfterIntermediateUpdate")?,
        provides_evaluate_discrete_states: a.flag("providesEvaluateDiscreteStates")?,
    })
}

/// A closed-set attribute, `default` when absent, with the variable named in the error.
fn choice<T>(
    a: &Attributes,
    name: &str,
    key: &str,
    default: T,
    from: fn(&str) -> Option<T>,
) -> Result<T> {
    match a.text(key) {
        None => Ok(default),
        Some(v) => from(&v).ok_or_else(|| {
            format!(
                "{} {name}: {key}=\"{v}\" is not a value FMI 3.0 allows",
                a.element
            )
            .into()
        }),
    }
}

/// A variable element of `ModelVariables` (its `derivative` still a value reference).
fn variable(kind: &[u8], a: &Attributes) -> Result<ScalarVariable> {
    let name = a
        .text("name")
        .ok_or_else(|| format!("a {} variable has no name", a.element))?;
    if let Some(what) = refused_variable(kind) {
        return Err(unsupported(kind, Some(name), what));
    }
    let Some(var_type) = variable_type(kind) else {
        return Err(format!("ModelVariables has an unknown element {}", a.element).into());
    };
    if a.text("causality").as_deref() == Some("structuralParameter") {
        return Err(unsupported(
            kind,
            Some(name),
            Unsupported::StructuralParameter,
        ));
    }
    if a.text("clocks").is_some() {
        return Err(unsupported(kind, Some(name), Unsupported::Clock));
    }
    let vr = a
        .text("valueReference")
        .ok_or_else(|| format!("{} {name} has no valueReference", a.element))?;
    let value_reference = vr.trim().parse::<u32>().map_err(|_| {
        format!(
            "{} {name}: valueReference=\"{vr}\" is not an unsigned integer",
            a.element
        )
    })?;
    let in_variable = |e: ParseError| ReadError::Parse(format!("{} {name}: {e}", a.element).into());
    let mut attributes = type_attributes(a).map_err(in_variable)?;
    attributes.declared_type = a.text("declaredType");
    Ok(ScalarVariable {
        value_reference,
        description: a.text("description"),
        causality: choice(a, &name, "causality", Causality::Local, Causality::from_xml)?,
        variability: choice(
            a,
            &name,
            "variability",
            default_variability(var_type),
            Variability::from_xml,
        )?,
        initial: choice(a, &name, "initial", None, |v| {
            Initial::from_xml(v).map(Some)
        })?,
        can_handle_multiple_set_per_time_instant: a
            .parsed(
                "canHandleMultipleSetPerTimeInstant",
                "a boolean",
                parse_bool,
            )
            .map_err(in_variable)?,
        var_type,
        attributes,
        start: a.text("start"),
        derivative: a.integer("derivative").map_err(in_variable)?,
        reinit: a.flag("reinit").map_err(in_variable)?,
        name,
    })
}

/// FMI 3.0's default `variability`: `continuous` for a Float64, `discrete` for the others
/// (FMI 3.0, 2.4.7.4; FMI 2.0's `continuous` default cannot apply to a non-Real).
fn default_variability(var_type: VarType) -> Variability {
    match var_type {
        VarType::Real => Variability::Continuous,
        _ => Variability::Discrete,
    }
}

/// An `Output`, `ContinuousStateDerivative`, `InitialUnknown` or `EventIndicator` (value
/// references still).
fn unknown(a: &Attributes) -> ParseResult<Unknown> {
    Ok(Unknown {
        index: a
            .integer("valueReference")?
            .ok_or_else(|| format!("a {} has no valueReference", a.element))?,
        dependencies: a.list("dependencies", |w| w.parse().ok())?,
        dependencies_kind: a.list("dependenciesKind", DependencyKind::from_xml)?,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const XML: &str = r#"<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="M" instantiationToken="{123}">
  <ModelExchange modelIdentifier="M_1" canGetAndSetFMUState="true" providesAdjointDerivatives="true"/>
  <CoSimulation modelIdentifier="M_1" canHandleVariableCommunicationStepSize="true"
    providesDirectionalDerivatives="true" canSerializeFMUState="true" hasEventMode="true"/>
  <UnitDefinitions>
    <Unit name="rad"><BaseUnit rad="1"/><DisplayUnit name="deg" factor="57.29577951308232"/></Unit>
  </UnitDefinitions>
  <TypeDefinitions>
    <Float64Type name="Angle" unit="rad" min="-4"/>
    <Float32Type name="Small"/>
    <EnumerationType name="Mode"><Item name="a" value="1"/><Item name="b" value="2"/></EnumerationType>
  </TypeDefinitions>
  <LogCategories><Category name="logAll" description="everything"/></LogCategories>
  <DefaultExperiment stopTime="3" stepSize="0.5"/>
  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous"/>
    <Float64 name="x" valueReference="10" causality="output" start="1.5" declaredType="Angle" nominal="2"/>
    <Float64 name="der(x)" valueReference="11" derivative="10"/>
    <Int32 name="n" valueReference="3" causality="parameter" variability="fixed" initial="exact" start="3"/>
    <Boolean name="flag" valueReference="4" start="true"/>
    <String name="s" valueReference="5" causality="parameter" variability="fixed"><Start value="a&amp;b"/></String>
    <Enumeration name="mode" valueReference="6" declaredType="Mode" start="2"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="10" dependencies=""/>
    <ContinuousStateDerivative valueReference="11" dependencies="10 3" dependenciesKind="dependent fixed"/>
    <InitialUnknown valueReference="10"/>
    <EventIndicator valueReference="10" dependencies="10"/>
  </ModelStructure>
  <Annotations><Annotation type="t"><ExclusiveMin variables="x"/></Annotation><Annotation type="pendulum-fmu"><ExclusiveMin variables="n"/></Annotation></Annotations>
</fmiModelDescription>"#;

    #[test]
    fn reads_fmi3_into_the_fmi2_terms() {
        let md = ModelDescription::parse_fmi3(XML).expect("parses");
        assert_eq!(fmi_version(XML).as_deref(), Ok("3.0"));
        assert_eq!(
            (md.fmi_version.as_str(), md.guid.as_str()),
            ("3.0", "{123}")
        );
        assert_eq!(md.model_identifier(), Some("M_1"));
        let cs = md.co_simulation.as_ref().expect("CoSimulation");
        assert!(cs.can_handle_variable_communication_step_size && cs.has_event_mode);
        assert!(cs.interface.provides_directional_derivative);
        assert!(cs.interface.can_serialize_fmu_state && !cs.interface.can_get_and_set_fmu_state);
        assert!(cs.interface.can_not_use_memory_management_functions);
        let me = md.model_exchange.as_ref().expect("ModelExchange");
        assert!(
            me.interface.can_get_and_set_fmu_state && me.interface.provides_adjoint_derivatives
        );
        // needsCompletedIntegratorStep absent (false): the step is not needed.
        assert!(me.completed_integrator_step_not_needed);
        assert_eq!(md.unit_definitions[0].display_units[0].name, "deg");
        let types: Vec<(&str, VarType)> = md
            .type_definitions
            .iter()
            .map(|t| (t.name.as_str(), t.var_type))
            .collect();
        assert_eq!(
            types,
            [("Angle", VarType::Real), ("Mode", VarType::Enumeration)]
        );
        assert_eq!(md.type_definitions[0].attributes.min, Some(-4.0));
        assert_eq!(md.type_definitions[1].items[1].value, 2);
        assert_eq!(
            md.log_categories[0].description.as_deref(),
            Some("everything")
        );
        assert_eq!(md.default_experiment.step_size, Some(0.5));
        assert_eq!(md.exclusive_min, ["n"]);
        let kinds: Vec<(&str, VarType, Variability)> = md
            .variables
            .iter()
            .map(|v| (v.name.as_str(), v.var_type, v.variability))
            .collect();
        use VarType::*;
        use Variability::*;
        assert_eq!(
            kinds,
            [
                ("time", Real, Continuous),
                ("x", Real, Continuous),
                ("der(x)", Real, Continuous),
                ("n", Integer, Fixed),
                ("flag", Boolean, Discrete),
                ("s", String, Fixed),
                ("mode", Enumeration, Discrete),
            ]
        );
        assert_eq!(md.variables[0].causality, Causality::Independent);
        let x = md.variable("x").expect("x");
        assert_eq!(
            (x.start_number(), x.attributes.nominal),
            (Some(1.5), Some(2.0))
        );
        assert_eq!(x.attributes.declared_type.as_deref(), Some("Angle"));
        // The derivative names x by value reference 10; the types hold x's 1-based index, 2.
        assert_eq!(md.variables[2].derivative, Some(2));
        assert_eq!(md.states(), [(1, 2)]);
        assert_eq!(
            md.variable("flag").and_then(|v| v.start_number()),
            Some(1.0)
        );
        assert_eq!(
            md.variable("s").and_then(|v| v.start.clone()).as_deref(),
            Some("a&b")
        );
        let s = &md.model_structure;
        assert_eq!(
            (s.outputs[0].index, s.outputs[0].dependencies.clone()),
            (2, Some(vec![]))
        );
        assert_eq!(s.derivatives[0].index, 3);
        assert_eq!(s.derivatives[0].dependencies, Some(vec![2, 4]));
        assert_eq!(
            s.derivatives[0].dependencies_kind,
            Some(vec![DependencyKind::Dependent, DependencyKind::Fixed])
        );
        assert_eq!(s.initial_unknowns[0].dependencies, None);
        assert_eq!(s.event_indicators[0].dependencies, Some(vec![2]));
        assert_eq!(md.number_of_event_indicators, 1);
        assert!(!md.scheduled_execution);
        let scheduled = XML.replace(
            "<CoSimulation ",
            r#"<ScheduledExecution modelIdentifier="M_1"/><CoSimulation "#,
        );
        assert!(
            ModelDescription::parse_fmi3(&scheduled)
                .expect("parses")
                .scheduled_execution
        );
    }

    /// The error for `XML` with `from` replaced by `to`.
    fn error(from: &str, to: &str) -> ReadError {
        assert!(XML.contains(from), "{from}");
        ModelDescription::parse_fmi3(&XML.replace(from, to)).expect_err(to)
    }

    #[test]
    fn refuses_what_the_types_cannot_hold_naming_the_element() {
        let flag = r#"<Boolean name="flag" valueReference="4" start="true"/>"#;
        let cases = [
            (
                r#"<Clock name="flag" valueReference="4"/>"#,
                "Clock",
                Unsupported::Clock,
            ),
            (
                r#"<Boolean name="flag" valueReference="4" clocks="9"/>"#,
                "Boolean",
                Unsupported::Clock,
            ),
            (
                r#"<Boolean name="flag" valueReference="4"><Dimension start="3"/></Boolean>"#,
                "Boolean",
                Unsupported::Array,
            ),
            (
                r#"<Binary name="flag" valueReference="4"/>"#,
                "Binary",
                Unsupported::Binary,
            ),
            (
                r#"<Float32 name="flag" valueReference="4"/>"#,
                "Float32",
                Unsupported::OtherType,
            ),
            (
                r#"<Int32 name="flag" valueReference="4" causality="structuralParameter"/>"#,
                "Int32",
                Unsupported::StructuralParameter,
            ),
        ];
        for (variable, element, what) in cases {
            let e = error(flag, variable);
            assert_eq!(
                e,
                ReadError::Unsupported {
                    element: element.into(),
                    name: Some("flag".into()),
                    what
                },
                "{variable}"
            );
            assert!(
                e.to_string().starts_with(&format!("{element} \"flag\": ")),
                "{e}"
            );
        }
        let clocked = error(
            "<InitialUnknown",
            r#"<ClockedState valueReference="4"/><InitialUnknown"#,
        );
        assert_eq!(
            clocked.to_string(),
            "ClockedState: clocks are not supported"
        );
    }

    #[test]
    fn says_what_is_wrong() {
        let text = |from, to| error(from, to).to_string();
        assert!(text(r#" instantiationToken="{123}""#, "").contains("no instantiationToken"));
        assert_eq!(
            text(r#"derivative="10""#, r#"derivative="12""#),
            "the derivative of der(x) names valueReference 12, which no variable has"
        );
        assert!(
            text(r#"dependencies="10 3""#, r#"dependencies="10 7""#).contains("valueReference 7")
        );
        assert!(text(r#"valueReference="6""#, r#"valueReference="5""#).contains("two variables"));
        assert_eq!(
            text(r#"causality="output""#, r#"causality="outptu""#),
            "Float64 x: causality=\"outptu\" is not a value FMI 3.0 allows"
        );
        assert!(fmi_version("<html/>").is_err());
        assert!(fmi_version("<a><b></a>").is_err());
        assert_eq!(
            fmi_version(r#"<?xml version="1.0"?><fmiModelDescription fmiVersion="2.0"/>"#)
                .as_deref(),
            Ok("2.0")
        );
    }
}
