//! The rules this project's own descriptions (`modelDescription/*.xml`) follow beyond FMI 2.0,
//! which the generated code relies on; `build.rs` refuses a description that breaks one. A
//! foreign FMU's description need not follow them (the master does not ask).

use crate::{Causality, Initial, ModelDescription, ScalarVariable, VarType, Variability};

/// Every rule `d` breaks, one message each (empty: none):
/// - value references 0, 1, 2, ... in order over the variables of every type (so a reference is
///   an index, and unique across types: FMI 3.0 requires that, FMI 2.0 does not);
/// - unique names;
/// - a `derivative` naming a Real variable;
/// - a start value exactly where the standard requires one;
/// - at most one independent variable, continuous, with neither initial nor start;
/// - each start parameter ([`start_parameters`]) fixed, with the unit and start of the variable
///   it initialises, which has `initial="exact"`;
/// - `ModelStructure` indices in range.
pub fn project_rules(d: &ModelDescription) -> Vec<String> {
    let mut broken = Vec::new();
    let mut names = std::collections::HashSet::new();
    for (i, v) in d.variables.iter().enumerate() {
        if v.value_reference as usize != i {
            broken.push(format!("{}: value references must be 0, 1, 2, ... in order, across all types (so a reference is an index, and unique: FMI 3.0 requires that, FMI 2.0 does not)", v.name));
        }
        if !names.insert(v.name.as_str()) {
            broken.push(format!("duplicate variable name {}", v.name));
        }
        if v.derivative.is_some_and(|state| {
            d.variable_at(state)
                .is_none_or(|s| s.var_type != VarType::Real)
        }) {
            broken.push(format!(
                "{}: derivative index out of range or not a Real variable",
                v.name
            ));
        }
        if needs_start(v) != v.start.is_some() {
            broken.push(format!(
                "{}: start value present/absent contrary to its causality/initial",
                v.name
            ));
        }
    }
    broken.extend(independent_rules(d));
    broken.extend(start_parameter_rules(d));
    broken.extend(structure_rules(d));
    broken
}

/// Whether FMI 2.0 requires `v` to have a start value.
fn needs_start(v: &ScalarVariable) -> bool {
    matches!(v.causality, Causality::Input | Causality::Parameter)
        || matches!(v.initial, Some(Initial::Exact | Initial::Approx))
}

fn independent_rules(d: &ModelDescription) -> Vec<String> {
    let independent: Vec<&ScalarVariable> = d
        .variables
        .iter()
        .filter(|v| v.causality == Causality::Independent)
        .collect();
    let mut broken = Vec::new();
    if independent.len() > 1 {
        broken.push(
            "at most one variable may have causality=\"independent\" (FMI 2.0, 2.2.7)".to_string(),
        );
    }
    for v in independent {
        if v.variability != Variability::Continuous || v.initial.is_some() || v.start.is_some() {
            broken.push(format!("{}: the independent variable must be continuous, with neither initial nor start (FMI 2.0, 2.2.7)", v.name));
        }
    }
    broken
}

fn start_parameter_rules(d: &ModelDescription) -> Vec<String> {
    start_parameters(d)
        .into_iter()
        .map(|(p, v)| (&d.variables[p], &d.variables[v]))
        .filter(|(p, v)| {
            !(p.variability == Variability::Fixed
                && v.initial == Some(Initial::Exact)
                && p.attributes.unit == v.attributes.unit
                && p.start_number() == v.start_number())
        })
        .map(|(p, v)| format!("{} must be a fixed parameter with the unit and start value of {}, which must have initial=\"exact\"", p.name, v.name))
        .collect()
}

fn structure_rules(d: &ModelDescription) -> Vec<String> {
    let s = &d.model_structure;
    s.outputs
        .iter()
        .chain(&s.derivatives)
        .chain(&s.initial_unknowns)
        .filter(|u| d.variable_at(u.index).is_none())
        .map(|u| format!("ModelStructure index {} out of range", u.index))
        .collect()
}

/// The start parameters, as (index of `NAME_start`, index of `NAME`): a parameter named after
/// another variable with `_start` appended initialises it (setting it sets both).
pub fn start_parameters(d: &ModelDescription) -> Vec<(usize, usize)> {
    d.variables
        .iter()
        .enumerate()
        .filter(|(_, p)| p.causality == Causality::Parameter)
        .filter_map(|(i, p)| {
            let name = p.name.strip_suffix("_start")?;
            let j = d.variables.iter().position(|v| v.name == name)?;
            Some((i, j))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn description(variables: &str) -> ModelDescription {
        let xml = format!(
            r#"<fmiModelDescription fmiVersion="2.0" guid="g"><ModelVariables>{variables}</ModelVariables>
            <ModelStructure><Outputs><Unknown index="1"/></Outputs></ModelStructure></fmiModelDescription>"#
        );
        ModelDescription::parse(&xml).expect("parses")
    }

    const X: &str = r#"<ScalarVariable name="x" valueReference="0" causality="output" initial="exact"><Real unit="m" start="1"/></ScalarVariable>"#;
    const X_START: &str = r#"<ScalarVariable name="x_start" valueReference="1" causality="parameter" variability="fixed" initial="exact"><Real unit="m" start="1"/></ScalarVariable>"#;
    const TIME: &str = r#"<ScalarVariable name="time" valueReference="2" causality="independent"><Real/></ScalarVariable>"#;

    #[test]
    fn a_description_that_follows_them_passes() {
        let d = description(&format!("{X}{X_START}{TIME}"));
        assert_eq!(project_rules(&d), Vec::<String>::new());
        assert_eq!(start_parameters(&d), [(1, 0)]);
    }

    #[test]
    fn each_rule_is_checked() {
        let broken = |variables: String| project_rules(&description(&variables)).join("\n");
        let shared_vr = X_START.replace(r#"valueReference="1""#, r#"valueReference="0""#);
        assert!(broken(format!("{X}{shared_vr}")).contains("value references must be 0, 1, 2"));
        let no_start = X.replace(r#" start="1""#, "");
        assert!(broken(no_start).contains("start value present/absent"));
        let other_start = X_START.replace(r#"start="1""#, r#"start="2""#);
        assert!(broken(format!("{X}{other_start}")).contains("x_start must be a fixed parameter"));
        let timed = TIME.replace("<Real/>", r#"<Real start="0"/>"#);
        assert!(broken(format!("{X}{X_START}{timed}")).contains("the independent variable"));
        let der = r#"<ScalarVariable name="der(x)" valueReference="1"><Real derivative="7"/></ScalarVariable>"#;
        assert!(broken(format!("{X}{der}")).contains("derivative index out of range"));
        assert!(broken(String::new()).contains("ModelStructure index 1 out of range"));
    }
}
