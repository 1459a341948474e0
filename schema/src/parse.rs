//! Reading a `modelDescription.xml` into [`ModelDescription`]: one pass over the elements, each
//! read where it belongs (a `Real` inside a `ScalarVariable` is the variable's type, inside a
//! `SimpleType` a type definition's); whatever the schema does not know is passed over.

use crate::*;
use quick_xml::events::{BytesStart, Event};
use quick_xml::Reader;

/// Why a text is not a model description this schema can read.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ParseError(String);

impl std::fmt::Display for ParseError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for ParseError {}

impl From<String> for ParseError {
    fn from(message: String) -> Self {
        ParseError(message)
    }
}

impl From<&str> for ParseError {
    fn from(message: &str) -> Self {
        ParseError(message.to_string())
    }
}

pub(crate) type Result<T> = std::result::Result<T, ParseError>;

/// One element's attributes, unescaped, with the element's name for messages (the FMI 3.0
/// reader, [`crate::read_fmi3`], reads its attributes with it too).
pub(crate) struct Attributes {
    pub(crate) element: String,
    pairs: Vec<(String, String)>,
}

impl Attributes {
    pub(crate) fn of(e: &BytesStart) -> Result<Attributes> {
        let element = String::from_utf8_lossy(e.name().as_ref()).into_owned();
        let pairs = e
            .attributes()
            .map(|a| {
                let a = a.map_err(|err| format!("modelDescription.xml: bad attribute: {err}"))?;
                let key = String::from_utf8_lossy(a.key.as_ref()).into_owned();
                let value = a
                    .unescape_value()
                    .map_err(|err| format!("modelDescription.xml: bad attribute {key}: {err}"))?
                    .into_owned();
                Ok((key, value))
            })
            .collect::<Result<_>>()?;
        Ok(Attributes { element, pairs })
    }

    pub(crate) fn text(&self, key: &str) -> Option<String> {
        self.pairs
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.clone())
    }

    pub(crate) fn required(&self, key: &str) -> Result<String> {
        self.text(key)
            .ok_or_else(|| format!("{} has no {key}", self.element).into())
    }

    /// `true`/`1` or `false`/`0`; `false` when absent.
    pub(crate) fn flag(&self, key: &str) -> Result<bool> {
        Ok(self.parsed(key, "a boolean", parse_bool)?.unwrap_or(false))
    }

    pub(crate) fn number(&self, key: &str) -> Result<Option<f64>> {
        self.parsed(key, "a number", |v| v.parse().ok())
    }

    pub(crate) fn integer<T: std::str::FromStr>(&self, key: &str) -> Result<Option<T>> {
        self.parsed(key, "an integer", |v| v.parse().ok())
    }

    pub(crate) fn parsed<T>(
        &self,
        key: &str,
        what: &str,
        f: impl Fn(&str) -> Option<T>,
    ) -> Result<Option<T>> {
        self.text(key)
            .map(|v| {
                f(v.trim())
                    .ok_or_else(|| format!("{} {key}=\"{v}\" is not {what}", self.element).into())
            })
            .transpose()
    }

    /// A closed-set attribute, `default` when absent.
    pub(crate) fn choice<T>(
        &self,
        key: &str,
        default: T,
        from: fn(&str) -> Option<T>,
    ) -> Result<T> {
        match self.text(key) {
            None => Ok(default),
            Some(v) => from(&v).ok_or_else(|| {
                format!(
                    "{} {key}=\"{v}\" is not a value FMI 2.0 allows",
                    self.element
                )
                .into()
            }),
        }
    }

    /// A whitespace-separated list, `None` when absent.
    pub(crate) fn list<T>(
        &self,
        key: &str,
        item: impl Fn(&str) -> Option<T>,
    ) -> Result<Option<Vec<T>>> {
        self.text(key)
            .map(|v| {
                v.split_whitespace()
                    .map(|word| {
                        item(word).ok_or_else(|| {
                            format!("{} {key}: \"{word}\" is not a valid entry", self.element)
                                .into()
                        })
                    })
                    .collect()
            })
            .transpose()
    }
}

pub(crate) fn parse_bool(text: &str) -> Option<bool> {
    match text {
        "true" | "1" => Some(true),
        "false" | "0" => Some(false),
        _ => None,
    }
}

/// What the FMI 2.0 parser is inside of, where that decides what an element means.
#[derive(Default)]
struct Reading {
    walk: Walk,
    /// The variable being read and whether its type element came.
    variable: Option<(ScalarVariable, bool)>,
}

/// What a pass keeps for both standards: the description so far, the open elements, whether
/// the root came and the vendor annotation's `Tool` being read.
#[derive(Default)]
pub(crate) struct Walk {
    pub(crate) description: ModelDescription,
    /// The open elements, outermost first.
    open: Vec<Vec<u8>>,
    root_seen: bool,
    tool: Option<String>,
}

impl Walk {
    /// The innermost open element's name.
    pub(crate) fn parent(&self) -> &[u8] {
        self.open.last().map_or(&[], |p| p.as_slice())
    }

    /// The description read, if it had its root element.
    pub(crate) fn finish(self) -> Result<ModelDescription> {
        if !self.root_seen {
            return Err("modelDescription.xml has no fmiModelDescription element".into());
        }
        Ok(self.description)
    }
}

/// The tool name of this project's vendor annotations.
pub(crate) const TOOL: &str = "pendulum-fmu";

/// One pass over a description's elements: what a reader of one standard does where an element
/// starts and ends, beyond the root and the elements both standards spell alike ([`walk`] reads
/// those).
pub(crate) trait Pass {
    type Error: From<ParseError>;
    /// The root's attribute that identifies the model (`guid`, `instantiationToken`).
    const TOKEN: &'static str;
    fn walk(&mut self) -> &mut Walk;
    /// Element `name` inside `parent`, with its attributes `a`.
    fn start(
        &mut self,
        parent: &[u8],
        name: &[u8],
        a: &Attributes,
    ) -> std::result::Result<(), Self::Error>;
    /// The end of element `name` (its parent innermost again).
    fn end(&mut self, name: &[u8]) -> std::result::Result<(), Self::Error>;
}

/// Drives `pass` over the elements of `xml`.
pub(crate) fn walk<P: Pass>(xml: &str, pass: &mut P) -> std::result::Result<(), P::Error> {
    let mut reader = Reader::from_str(xml);
    loop {
        let event = reader
            .read_event()
            .map_err(|e| ParseError(format!("modelDescription.xml is not well-formed XML: {e}")))?;
        match event {
            Event::Eof => return Ok(()),
            Event::Start(e) => {
                start(pass, &e)?;
                pass.walk().open.push(e.name().as_ref().to_vec());
            }
            Event::Empty(e) => {
                start(pass, &e)?;
                pass.end(e.name().as_ref())?;
            }
            Event::End(e) => {
                pass.walk().open.pop();
                pass.end(e.name().as_ref())?;
            }
            _ => {}
        }
    }
}

/// The start of element `e`: the root and the elements both standards spell alike read here,
/// any other handed to `pass`.
fn start<P: Pass>(pass: &mut P, e: &BytesStart) -> std::result::Result<(), P::Error> {
    let name = e.name();
    let name = name.as_ref();
    let a = Attributes::of(e)?;
    let w = pass.walk();
    let parent = w.parent().to_vec();
    if shared_element(&mut w.description, &mut w.tool, &parent, name, &a)? {
        return Ok(());
    }
    if name == b"fmiModelDescription" && w.open.is_empty() {
        w.root_seen = true;
        return Ok(root(&mut w.description, &a, P::TOKEN)?);
    }
    pass.start(&parent, name, &a)
}

pub(crate) fn model_description(xml: &str) -> Result<ModelDescription> {
    let mut reading = Reading::default();
    walk(xml, &mut reading)?;
    reading.walk.finish()
}

impl Pass for Reading {
    type Error = ParseError;
    const TOKEN: &'static str = "guid";

    fn walk(&mut self) -> &mut Walk {
        &mut self.walk
    }

    fn start(&mut self, parent: &[u8], name: &[u8], a: &Attributes) -> Result<()> {
        let d = &mut self.walk.description;
        match (parent, name) {
            (b"fmiModelDescription", b"ModelExchange") => {
                d.model_exchange = Some(ModelExchange {
                    interface: interface(a)?,
                    completed_integrator_step_not_needed: a
                        .flag("completedIntegratorStepNotNeeded")?,
                    provides_evaluate_discrete_states: false,
                });
            }
            (b"fmiModelDescription", b"CoSimulation") => d.co_simulation = Some(co_simulation(a)?),
            (b"TypeDefinitions", b"SimpleType") => d.type_definitions.push(SimpleType {
                name: a.required("name")?,
                description: a.text("description"),
                var_type: VarType::Real,
                attributes: TypeAttributes::default(),
                items: Vec::new(),
            }),
            (b"SimpleType", kind) => {
                if let (Some(t), Some(var_type)) = (d.type_definitions.last_mut(), type_of(kind)) {
                    t.var_type = var_type;
                    t.attributes = type_attributes(a)?;
                }
            }
            (b"ModelVariables", b"ScalarVariable") => {
                self.variable = Some((scalar_variable(a)?, false));
            }
            (b"ScalarVariable", kind) => self.variable_type(kind, a)?,
            (b"Outputs" | b"Derivatives" | b"InitialUnknowns", b"Unknown") => {
                let unknown = unknown(a)?;
                let s = &mut d.model_structure;
                match parent {
                    b"Outputs" => s.outputs.push(unknown),
                    b"Derivatives" => s.derivatives.push(unknown),
                    _ => s.initial_unknowns.push(unknown),
                }
            }
            _ => {}
        }
        Ok(())
    }

    fn end(&mut self, name: &[u8]) -> Result<()> {
        if name != b"ScalarVariable" || self.walk.parent() != b"ModelVariables" {
            return Ok(());
        }
        match self.variable.take() {
            Some((variable, true)) => self.walk.description.variables.push(variable),
            Some((variable, false)) => {
                return Err(format!(
                    "ScalarVariable {} has no type element (Real, Integer, ...)",
                    variable.name
                )
                .into())
            }
            None => {}
        }
        Ok(())
    }
}

impl Reading {
    /// The type element of the variable being read (the first, should there be more).
    fn variable_type(&mut self, kind: &[u8], a: &Attributes) -> Result<()> {
        let (Some((variable, typed)), Some(var_type)) = (self.variable.as_mut(), type_of(kind))
        else {
            return Ok(());
        };
        if *typed {
            return Ok(());
        }
        *typed = true;
        variable.var_type = var_type;
        variable.attributes = type_attributes(a)?;
        variable.attributes.declared_type = a.text("declaredType");
        variable.start = a.text("start");
        variable.derivative = a.integer("derivative")?;
        variable.reinit = a.flag("reinit")?;
        Ok(())
    }
}

/// The elements both standards spell alike (units, enumeration items, log categories, the
/// default experiment, this project's vendor annotation), read into `d`; `Ok(true)` when
/// `name` inside `parent` was one of them. `tool` is the vendor annotation's `Tool` being read.
pub(crate) fn shared_element(
    d: &mut ModelDescription,
    tool: &mut Option<String>,
    parent: &[u8],
    name: &[u8],
    a: &Attributes,
) -> Result<bool> {
    match (parent, name) {
        (b"UnitDefinitions", b"Unit") => d.unit_definitions.push(Unit {
            name: a.required("name")?,
            ..Unit::default()
        }),
        (b"Unit", b"BaseUnit") => {
            if let Some(unit) = d.unit_definitions.last_mut() {
                unit.base_unit = Some(base_unit(a)?);
            }
        }
        (b"Unit", b"DisplayUnit") => {
            if let Some(unit) = d.unit_definitions.last_mut() {
                unit.display_units.push(DisplayUnit {
                    name: a.required("name")?,
                    factor: a.number("factor")?.unwrap_or(1.0),
                    offset: a.number("offset")?.unwrap_or(0.0),
                });
            }
        }
        // FMI 2.0: a SimpleType's Enumeration; FMI 3.0: an EnumerationType.
        (b"Enumeration" | b"EnumerationType", b"Item") => {
            if let Some(t) = d.type_definitions.last_mut() {
                t.items.push(EnumerationItem {
                    name: a.required("name")?,
                    value: a
                        .integer("value")?
                        .ok_or("an enumeration Item has no value")?,
                    description: a.text("description"),
                });
            }
        }
        (b"LogCategories", b"Category") => d.log_categories.push(LogCategory {
            name: a.required("name")?,
            description: a.text("description"),
        }),
        (b"fmiModelDescription", b"DefaultExperiment") => {
            d.default_experiment = default_experiment(a)?
        }
        // FMI 2.0: <VendorAnnotations><Tool name=...>; FMI 3.0: <Annotations><Annotation type=...>.
        (b"VendorAnnotations", b"Tool") => *tool = a.text("name"),
        (b"Annotations", b"Annotation") => *tool = a.text("type"),
        (b"Tool" | b"Annotation", b"ExclusiveMin") if tool.as_deref() == Some(TOOL) => {
            let names = a.list("variables", |name| Some(name.to_string()))?;
            d.exclusive_min
                .extend(names.ok_or("ExclusiveMin has no variables")?);
        }
        _ => return Ok(false),
    }
    Ok(true)
}

/// The root element's attributes; `token` names the model's identity string (FMI 2.0's `guid`,
/// FMI 3.0's `instantiationToken`).
pub(crate) fn root(d: &mut ModelDescription, a: &Attributes, token: &str) -> Result<()> {
    d.fmi_version = a
        .text("fmiVersion")
        .ok_or("modelDescription.xml has no fmiVersion")?;
    d.model_name = a.text("modelName").unwrap_or_default();
    d.guid = a
        .text(token)
        .ok_or_else(|| format!("modelDescription.xml has no {token}"))?;
    d.description = a.text("description");
    d.author = a.text("author");
    d.version = a.text("version");
    d.copyright = a.text("copyright");
    d.license = a.text("license");
    d.generation_tool = a.text("generationTool");
    d.generation_date_and_time = a.text("generationDateAndTime");
    d.variable_naming_convention = a.text("variableNamingConvention");
    d.number_of_event_indicators = a.integer("numberOfEventIndicators")?.unwrap_or(0);
    Ok(())
}

fn interface(a: &Attributes) -> Result<Interface> {
    Ok(Interface {
        model_identifier: a.required("modelIdentifier")?,
        needs_execution_tool: a.flag("needsExecutionTool")?,
        can_be_instantiated_only_once_per_process: a.flag("canBeInstantiatedOnlyOncePerProcess")?,
        can_not_use_memory_management_functions: a.flag("canNotUseMemoryManagementFunctions")?,
        can_get_and_set_fmu_state: a.flag("canGetAndSetFMUstate")?,
        can_serialize_fmu_state: a.flag("canSerializeFMUstate")?,
        provides_directional_derivative: a.flag("providesDirectionalDerivative")?,
        ..Interface::default()
    })
}

fn co_simulation(a: &Attributes) -> Result<CoSimulation> {
    Ok(CoSimulation {
        interface: interface(a)?,
        can_handle_variable_communication_step_size: a
            .flag("canHandleVariableCommunicationStepSize")?,
        can_interpolate_inputs: a.flag("canInterpolateInputs")?,
        max_output_derivative_order: a.integer("maxOutputDerivativeOrder")?.unwrap_or(0),
        can_run_asynchronously: a.flag("canRunAsynchronuously")?,
        ..CoSimulation::default()
    })
}

fn base_unit(a: &Attributes) -> Result<BaseUnit> {
    let exponent = |key: &str| -> Result<i32> { Ok(a.integer(key)?.unwrap_or(0)) };
    Ok(BaseUnit {
        kg: exponent("kg")?,
        m: exponent("m")?,
        s: exponent("s")?,
        a: exponent("A")?,
        k: exponent("K")?,
        mol: exponent("mol")?,
        cd: exponent("cd")?,
        rad: exponent("rad")?,
        factor: a.number("factor")?.unwrap_or(1.0),
        offset: a.number("offset")?.unwrap_or(0.0),
    })
}

fn type_of(element: &[u8]) -> Option<VarType> {
    VarType::from_xml(std::str::from_utf8(element).ok()?)
}

pub(crate) fn type_attributes(a: &Attributes) -> Result<TypeAttributes> {
    Ok(TypeAttributes {
        declared_type: None,
        quantity: a.text("quantity"),
        unit: a.text("unit"),
        display_unit: a.text("displayUnit"),
        relative_quantity: a.flag("relativeQuantity")?,
        min: a.number("min")?,
        max: a.number("max")?,
        nominal: a.number("nominal")?,
        unbounded: a.flag("unbounded")?,
    })
}

fn default_experiment(a: &Attributes) -> Result<DefaultExperiment> {
    Ok(DefaultExperiment {
        start_time: a.number("startTime")?,
        stop_time: a.number("stopTime")?,
        tolerance: a.number("tolerance")?,
        step_size: a.number("stepSize")?,
    })
}

fn scalar_variable(a: &Attributes) -> Result<ScalarVariable> {
    let name = a.text("name").ok_or("a ScalarVariable has no name")?;
    let vr = a
        .text("valueReference")
        .ok_or_else(|| format!("ScalarVariable {name} has no valueReference"))?;
    let value_reference = vr.trim().parse::<u32>().map_err(|_| {
        format!("ScalarVariable {name}: valueReference=\"{vr}\" is not an unsigned integer")
    })?;
    let in_variable = |e: ParseError| ParseError(format!("ScalarVariable {name}: {e}"));
    Ok(ScalarVariable {
        value_reference,
        description: a.text("description"),
        causality: a
            .choice("causality", Causality::Local, Causality::from_xml)
            .map_err(in_variable)?,
        variability: a
            .choice(
                "variability",
                Variability::Continuous,
                Variability::from_xml,
            )
            .map_err(in_variable)?,
        initial: a
            .choice("initial", None, |v| Initial::from_xml(v).map(Some))
            .map_err(in_variable)?,
        can_handle_multiple_set_per_time_instant: a
            .parsed(
                "canHandleMultipleSetPerTimeInstant",
                "a boolean",
                parse_bool,
            )
            .map_err(in_variable)?,
        var_type: VarType::Real,
        attributes: TypeAttributes::default(),
        start: None,
        derivative: None,
        reinit: false,
        name,
    })
}

fn unknown(a: &Attributes) -> Result<Unknown> {
    Ok(Unknown {
        index: a.integer("index")?.ok_or("an Unknown has no index")?,
        dependencies: a.list("dependencies", |w| w.parse().ok())?,
        dependencies_kind: a.list("dependenciesKind", DependencyKind::from_xml)?,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const XML: &str = r#"<?xml version="1.0"?>
<fmiModelDescription fmiVersion="2.0" modelName="M" guid="{123}" numberOfEventIndicators="2">
  <ModelExchange modelIdentifier="M_1" canGetAndSetFMUstate="true"/>
  <CoSimulation modelIdentifier="M_1" canHandleVariableCommunicationStepSize="1"/>
  <UnitDefinitions>
    <Unit name="rad"><BaseUnit rad="1"/><DisplayUnit name="deg" factor="57.29577951308232"/></Unit>
  </UnitDefinitions>
  <TypeDefinitions>
    <SimpleType name="Angle"><Real unit="rad" min="-4"/></SimpleType>
    <SimpleType name="Mode"><Enumeration><Item name="a" value="1"/><Item name="b" value="2"/></Enumeration></SimpleType>
  </TypeDefinitions>
  <LogCategories><Category name="logAll" description="everything"/></LogCategories>
  <DefaultExperiment stopTime="3" stepSize="0.5" tolerance="1e-6"/>
  <VendorAnnotations><Tool name="t"><Real start="99"/><ExclusiveMin variables="n"/></Tool><Tool name="pendulum-fmu"><ExclusiveMin variables="a&amp;b n"/></Tool></VendorAnnotations>
  <ModelVariables>
    <ScalarVariable name="a&amp;b" valueReference="4" causality="output"><Real start="1.5" nominal="2" declaredType="Angle"/></ScalarVariable>
    <ScalarVariable name="der(a)" valueReference="5"><Real derivative="1"/></ScalarVariable>
    <ScalarVariable name="n" valueReference="1" causality="parameter" variability="fixed" initial="exact"><Integer start="3"/></ScalarVariable>
    <ScalarVariable name="flag" valueReference="2"><Boolean start="true"/><Annotations/></ScalarVariable>
    <ScalarVariable name="mode" valueReference="3"><Enumeration declaredType="Mode" start="2"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs><Unknown index="1" dependencies="" /></Outputs>
    <Derivatives><Unknown index="2" dependencies="1 3" dependenciesKind="dependent fixed"/></Derivatives>
    <InitialUnknowns><Unknown index="1"/></InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>"#;

    #[test]
    fn reads_every_part() {
        let md = ModelDescription::parse(XML).expect("parses");
        assert_eq!(md.guid, "{123}");
        assert_eq!(md.number_of_event_indicators, 2);
        assert_eq!(md.model_identifier(), Some("M_1"));
        let cs = md.co_simulation.as_ref().expect("CoSimulation");
        assert!(cs.can_handle_variable_communication_step_size);
        assert!(!cs.interface.can_get_and_set_fmu_state);
        let me = md.model_exchange.as_ref().expect("ModelExchange");
        assert!(me.interface.can_get_and_set_fmu_state);
        assert_eq!(md.unit_definitions[0].base_unit.map(|b| b.rad), Some(1));
        assert_eq!(md.unit_definitions[0].display_units[0].name, "deg");
        assert_eq!(md.type_definitions[0].attributes.min, Some(-4.0));
        assert_eq!(md.type_definitions[1].var_type, VarType::Enumeration);
        assert_eq!(md.type_definitions[1].items.len(), 2);
        assert_eq!(md.log_categories[0].name, "logAll");
        assert_eq!(md.default_experiment.tolerance, Some(1e-6));
        assert_eq!(md.exclusive_min, ["a&b", "n"]);
        assert!(md.is_exclusive_min("n") && !md.is_exclusive_min("flag"));
        assert_eq!(md.default_experiment.start_time, None);
        let names: Vec<&str> = md.variables.iter().map(|v| v.name.as_str()).collect();
        assert_eq!(names, ["a&b", "der(a)", "n", "flag", "mode"]);
        let a = &md.variables[0];
        assert_eq!(
            (a.causality, a.variability),
            (Causality::Output, Variability::Continuous)
        );
        assert_eq!(a.start_number(), Some(1.5));
        assert_eq!(a.attributes.nominal, Some(2.0));
        assert_eq!(a.attributes.declared_type.as_deref(), Some("Angle"));
        assert_eq!(md.variables[1].causality, Causality::Local);
        assert_eq!(md.states(), [(0, 1)]);
        assert_eq!(md.variables[2].initial, Some(Initial::Exact));
        assert_eq!(md.variables[2].start_number(), Some(3.0));
        assert_eq!(md.variables[3].start_number(), Some(1.0));
        assert_eq!(md.variables[4].var_type, VarType::Enumeration);
        let s = &md.model_structure;
        assert_eq!(s.outputs[0].dependencies, Some(vec![]));
        assert_eq!(s.derivatives[0].dependencies, Some(vec![1, 3]));
        assert_eq!(
            s.derivatives[0].dependencies_kind,
            Some(vec![DependencyKind::Dependent, DependencyKind::Fixed])
        );
        assert_eq!(s.initial_unknowns[0].dependencies, None);
    }

    #[test]
    fn says_what_is_wrong() {
        let error = |xml: &str| ModelDescription::parse(xml).expect_err(xml).to_string();
        assert!(error("<a><b></a>").contains("not well-formed"));
        assert!(error("<html/>").contains("no fmiModelDescription"));
        assert!(error(&XML.replace(r#" guid="{123}""#, "")).contains("no guid"));
        let untyped = XML.replace(r#"<Boolean start="true"/>"#, "");
        assert!(error(&untyped).contains("ScalarVariable flag has no type element"));
        let causality = XML.replace(r#""output""#, r#""outptu""#);
        assert_eq!(
            error(&causality),
            "ScalarVariable a&b: ScalarVariable causality=\"outptu\" is not a value FMI 2.0 allows"
        );
        let vr = XML.replace(r#"valueReference="4""#, r#"valueReference="-4""#);
        assert!(error(&vr).contains("valueReference=\"-4\" is not an unsigned integer"));
        let step = XML.replace(r#"stepSize="0.5""#, r#"stepSize="half""#);
        assert_eq!(
            error(&step),
            "DefaultExperiment stepSize=\"half\" is not a number"
        );
        let exclusive = XML.replace(
            r#"<ExclusiveMin variables="a&amp;b n"/>"#,
            "<ExclusiveMin/>",
        );
        assert_eq!(error(&exclusive), "ExclusiveMin has no variables");
        let deps = XML.replace(r#"dependencies="1 3""#, r#"dependencies="1 x""#);
        assert!(error(&deps).contains("\"x\" is not a valid entry"));
    }
}
