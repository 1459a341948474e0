//! The FMI layer's reading of numbers as Integer and Boolean values (an FMU state holds every
//! value as an f64) and the bounds rules the documentation states, against the standard's ranges
//! and the model descriptions.

use pendulum_fmu::fmi::variables::{boolean_of, integer_of};

#[test]
fn a_number_is_an_integer_only_when_it_is_whole_and_within_the_32_bit_range() {
    let cases = [
        (0.0, Some(0)),
        (3.0, Some(3)),
        (-7.0, Some(-7)),
        (2_147_483_647.0, Some(i32::MAX)),
        (-2_147_483_648.0, Some(i32::MIN)),
        (2_147_483_648.0, None),
        (-2_147_483_649.0, None),
        (0.5, None),
        (-2.25, None),
        (1e300, None),
        (f64::INFINITY, None),
        (f64::NEG_INFINITY, None),
        (f64::NAN, None),
    ];
    for (x, expected) in cases {
        assert_eq!(integer_of(x), expected, "integer_of({x})");
    }
}

#[test]
fn a_number_is_a_boolean_only_when_it_is_0_or_1() {
    let cases = [
        (0.0, Some(false)),
        (1.0, Some(true)),
        (0.5, None),
        (2.0, None),
        (-1.0, None),
        (f64::NAN, None),
    ];
    for (x, expected) in cases {
        assert_eq!(boolean_of(x), expected, "boolean_of({x})");
    }
}

/// The rules as InvertedPendulum.xml makes them: `M` has min="0" and is listed in the vendor
/// annotation ExclusiveMin (so `M > 0`), `c` has min="0" alone (`c >= 0`), `x` has no bounds.
#[test]
fn the_bounds_rules_are_the_model_descriptions() {
    let info = pendulum_fmu::models::find("InvertedPendulum")
        .expect("the plant")
        .info;
    let rule = |name: &str| info.variable_by_name(name).expect(name).bounds_rule();
    assert_eq!(rule("M").as_deref(), Some("M > 0"));
    assert_eq!(rule("c").as_deref(), Some("c >= 0"));
    assert_eq!(rule("x"), None);
}
