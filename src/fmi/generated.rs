//! The code of every model's generated module. `build.rs` reads `modelDescription/<Model>.xml`
//! and writes one `model_module!` invocation per model: data only (value references, start
//! values, attributes); the code those data become is here, where the compiler and rustfmt see it.

/// A stored value's type (`f64`, `i32`, `bool`, `String`): what each FMI accessor of a model's
/// `Values` gives for it. An accessor of another type answers `None`/`false`, as for a value
/// reference the model does not have.
pub trait Stored {
    /// The value as an FMU state's number (`None` for a String, which a state keeps apart).
    fn number(&self) -> Option<f64>;
    /// Sets the value from an FMU state's number; `false` when it is not one of this type
    /// (an Integer not an integer in range, a Boolean not 0 or 1).
    fn set_number(&mut self, x: f64) -> bool;
    /// The value as a Real, `None` unless it is one.
    #[inline]
    fn real(&self) -> Option<f64> {
        None
    }
    #[inline]
    fn set_real(&mut self, _value: f64) -> bool {
        false
    }
    #[inline]
    fn integer(&self) -> Option<i32> {
        None
    }
    #[inline]
    fn set_integer(&mut self, _value: i32) -> bool {
        false
    }
    #[inline]
    fn boolean(&self) -> Option<bool> {
        None
    }
    #[inline]
    fn set_boolean(&mut self, _value: bool) -> bool {
        false
    }
    #[inline]
    fn string(&self) -> Option<&str> {
        None
    }
    #[inline]
    fn set_string(&mut self, _value: &str) -> bool {
        false
    }
}

/// Sets `slot` to `value` if there is one; whether there was.
fn store<T>(slot: &mut T, value: Option<T>) -> bool {
    value.map(|v| *slot = v).is_some()
}

impl Stored for f64 {
    #[inline]
    fn number(&self) -> Option<f64> {
        Some(*self)
    }
    #[inline]
    fn set_number(&mut self, x: f64) -> bool {
        store(self, Some(x))
    }
    #[inline]
    fn real(&self) -> Option<f64> {
        Some(*self)
    }
    #[inline]
    fn set_real(&mut self, value: f64) -> bool {
        store(self, Some(value))
    }
}

impl Stored for i32 {
    #[inline]
    fn number(&self) -> Option<f64> {
        Some(f64::from(*self))
    }
    #[inline]
    fn set_number(&mut self, x: f64) -> bool {
        store(self, super::variables::integer_of(x))
    }
    #[inline]
    fn integer(&self) -> Option<i32> {
        Some(*self)
    }
    #[inline]
    fn set_integer(&mut self, value: i32) -> bool {
        store(self, Some(value))
    }
}

impl Stored for bool {
    #[inline]
    fn number(&self) -> Option<f64> {
        Some(f64::from(u8::from(*self)))
    }
    #[inline]
    fn set_number(&mut self, x: f64) -> bool {
        store(self, super::variables::boolean_of(x))
    }
    #[inline]
    fn boolean(&self) -> Option<bool> {
        Some(*self)
    }
    #[inline]
    fn set_boolean(&mut self, value: bool) -> bool {
        store(self, Some(value))
    }
}

impl Stored for String {
    #[inline]
    fn number(&self) -> Option<f64> {
        None
    }
    #[inline]
    fn set_number(&mut self, _x: f64) -> bool {
        false
    }
    #[inline]
    fn string(&self) -> Option<&str> {
        Some(self)
    }
    #[inline]
    fn set_string(&mut self, value: &str) -> bool {
        value.clone_into(self);
        true
    }
}

/// The Rust type of an FMI type.
macro_rules! value_type {
    (Real) => {
        f64
    };
    (Integer) => {
        i32
    };
    (Boolean) => {
        bool
    };
    (String) => {
        String
    };
}

/// A start value as [`crate::fmi::VariableInfo::start`] has it: a number, or `None` (a String's,
/// or none).
macro_rules! start_number {
    ($kind:ident []) => {
        None
    };
    (String [$start:literal]) => {
        None
    };
    (Boolean [$start:literal]) => {
        Some($start as u8 as f64)
    };
    ($kind:ident [$start:literal]) => {
        Some($start as f64)
    };
}

/// A start value as `Values::default` holds it (the type's default for a calculated variable,
/// which the model computes before it is read).
macro_rules! start_value {
    ($kind:ident []) => {
        Default::default()
    };
    (String [$start:literal]) => {
        String::from($start)
    };
    ($kind:ident [$start:literal]) => {
        $start
    };
}

/// `Some(x)` of `[x]`, `None` of `[]`.
macro_rules! optional {
    ([]) => {
        None
    };
    ([$x:literal]) => {
        Some($x)
    };
}

/// `Some(Initial::X)` of `[X]`, `None` of `[]`.
macro_rules! initial {
    ([]) => {
        None
    };
    ([$initial:ident]) => {
        Some($crate::fmi::Initial::$initial)
    };
}

/// `$body` on the stored value of `$vr` (`$s` bound to it, by `&` or `&mut`), or `$default` for
/// a reference not among `$ident` (the independent variable's included): one `match`, each arm
/// statically typed, so an accessor of one type costs a jump.
macro_rules! on_stored {
    ($values:expr, $vr:expr, [$($ident:ident),*], &mut $s:ident => $body:expr, $default:expr) => {
        match $vr {
            $(vr::$ident => {
                let $s = &mut $values.$ident;
                $body
            })*
            _ => $default,
        }
    };
    ($values:expr, $vr:expr, [$($ident:ident),*], &$s:ident => $body:expr, $default:expr) => {
        match $vr {
            $(vr::$ident => {
                let $s = &$values.$ident;
                $body
            })*
            _ => $default,
        }
    };
}

/// One model's generated module: its constants, `VARIABLES`, `INFO`, the `Values` struct with
/// its accessors and FMU-state conversions, and the model's hooks file as a child module whose
/// items it re-exports. `build.rs` writes the invocations (`model_descriptions.rs` in `OUT_DIR`).
///
/// `variables` are every variable but the independent one, in value-reference order, as
/// `ident = vr: Kind (name, Causality, Variability, [Initial], [start], unit, description, [min],
/// [max], exclusive_min)`;
/// `numbers` the non-String ones and `strings` the String ones among them, each in that order.
macro_rules! model_module {
    (
        $(#[$doc:meta])*
        module $module:ident;
        model $model:ident;
        hooks $hooks:literal;
        identifier $identifier:literal;
        guid $guid:literal;
        xml $xml:literal;
        documentation $documentation:literal;
        experiment ($start_time:literal, $stop_time:literal, $step_size:literal, [$($tolerance:literal)?]);
        log_categories [$($category:literal),*];
        model_exchange $model_exchange:literal;
        states [$($state:literal),*];
        derivatives [$($derivative:literal),*];
        nominals [$($nominal:literal),*];
        event_indicators $event_indicators:literal;
        start_parameters [$(($parameter:literal, $initialised:literal)),*];
        independent $time:ident = $time_vr:literal ($time_name:literal, $time_unit:literal, $time_description:literal);
        variables {
            $($ident:ident = $vr:literal : $kind:ident (
                $name:literal, $causality:ident, $variability:ident, [$($initial:ident)?],
                [$($start:literal)?], $unit:literal, $description:literal,
                [$($min:literal)?], [$($max:literal)?], $exclusive_min:literal
            )),* $(,)?
        }
        numbers [$($number:ident),*];
        strings [$($string:ident),*];
    ) => {
        $(#[$doc])*
        pub mod $module {
            #![allow(non_snake_case, non_upper_case_globals, dead_code, clippy::approx_constant)]
            use $crate::fmi::generated::Stored;
            use $crate::fmi::variables::{Causality, ModelInfo, VariableInfo, VariableKind, Variability};

            pub const MODEL_IDENTIFIER: &str = $identifier;
            pub const GUID: &str = $guid;
            /// The model's own part of its documentation page (its `.html`, includes expanded).
            pub const DOCUMENTATION_HTML: &str = $documentation;
            /// The `modelDescription.xml` packaged into the FMU (the source with its GUID filled in).
            pub const MODEL_DESCRIPTION_XML: &str = include_str!(concat!(env!("OUT_DIR"), "/", $xml));
            pub const DEFAULT_START_TIME: f64 = $start_time;
            pub const DEFAULT_STOP_TIME: f64 = $stop_time;
            pub const DEFAULT_STEP_SIZE: f64 = $step_size;
            /// `DefaultExperiment`'s `tolerance` (for a variable-step importer, Model Exchange).
            pub const DEFAULT_TOLERANCE: Option<f64> = $crate::fmi::generated::optional!([$($tolerance)?]);
            pub const LOG_CATEGORIES: &[&str] = &[$($category),*];
            pub const MODEL_EXCHANGE: bool = $model_exchange;
            /// Value references of the continuous states, in the order of their derivatives.
            pub const CONTINUOUS_STATES: &[u32] = &[$($state),*];
            /// Value references of the state derivatives (ModelStructure/Derivatives).
            pub const DERIVATIVES: &[u32] = &[$($derivative),*];
            /// `numberOfEventIndicators`.
            pub const EVENT_INDICATORS: usize = $event_indicators;
            /// The nominal values of the continuous states (their `nominal`, else 1).
            pub const NOMINALS: &[f64] = &[$($nominal),*];

            /// Value references, one constant per variable.
            pub mod vr {
                $(pub const $ident: u32 = $vr;)*
                pub const $time: u32 = $time_vr;
            }

            /// Every variable, indexed by value reference (the independent one last).
            pub const VARIABLES: &[VariableInfo] = &[
                $(VariableInfo {
                    name: $name,
                    kind: VariableKind::$kind,
                    value_reference: $vr,
                    causality: Causality::$causality,
                    variability: Variability::$variability,
                    initial: $crate::fmi::generated::initial!([$($initial)?]),
                    start: $crate::fmi::generated::start_number!($kind [$($start)?]),
                    unit: $unit,
                    description: $description,
                    min: $crate::fmi::generated::optional!([$($min)?]),
                    max: $crate::fmi::generated::optional!([$($max)?]),
                    exclusive_min: $exclusive_min,
                },)*
                VariableInfo {
                    name: $time_name,
                    kind: VariableKind::Real,
                    value_reference: $time_vr,
                    causality: Causality::Independent,
                    variability: Variability::Continuous,
                    initial: None,
                    start: None,
                    unit: $time_unit,
                    description: $time_description,
                    min: None,
                    max: None,
                    exclusive_min: false,
                },
            ];

            pub static INFO: ModelInfo = ModelInfo {
                model_identifier: MODEL_IDENTIFIER,
                guid: GUID,
                model_description_xml: MODEL_DESCRIPTION_XML,
                variables: VARIABLES,
                log_categories: LOG_CATEGORIES,
                default_start_time: DEFAULT_START_TIME,
                default_stop_time: DEFAULT_STOP_TIME,
                default_step_size: DEFAULT_STEP_SIZE,
                default_tolerance: DEFAULT_TOLERANCE,
                documentation_html: DOCUMENTATION_HTML,
                model_exchange: MODEL_EXCHANGE,
                continuous_states: CONTINUOUS_STATES,
                derivatives: DERIVATIVES,
                nominals: NOMINALS,
                event_indicators: EVENT_INDICATORS,
                start_parameters: Values::START_PARAMETERS,
            };

            /// The values of all variables but the independent one (time, which the FMI layer
            /// keeps), one field each; `Default` holds the start values (the type's default for
            /// calculated variables, which the model computes before they are read).
            #[derive(Clone, Debug, PartialEq)]
            pub struct Values {
                $(#[doc = $description] pub $ident: $crate::fmi::generated::value_type!($kind),)*
            }

            impl Default for Values {
                fn default() -> Self {
                    Self {
                        $($ident: $crate::fmi::generated::start_value!($kind [$($start)?]),)*
                    }
                }
            }

            impl Values {
                /// `(NAME_start, NAME)`: the start parameters and the variables they initialise.
                pub const START_PARAMETERS: &'static [(u32, u32)] = &[$(($parameter, $initialised)),*];

                /// How many numbers an FMU state holds of them (every value but the Strings).
                pub const COUNT: usize = [$(stringify!($number)),*].len();

                /// The variable that start parameter `vr` (`NAME_start`) initialises: setting the
                /// parameter sets it too. `None` for any other reference.
                pub fn set_by_start_parameter(vr: u32) -> Option<u32> {
                    Self::START_PARAMETERS.iter().find(|(p, _)| *p == vr).map(|(_, v)| *v)
                }

                /// The value of Real variable `vr`, or `None` for any other reference (and for the
                /// independent variable, which is not stored here).
                pub fn get(&self, vr: u32) -> Option<f64> {
                    $crate::fmi::generated::on_stored!(self, vr, [$($ident),*], &s => s.real(), None)
                }

                /// Sets Real variable `vr`; `false` for any other reference (and for the
                /// independent variable).
                pub fn set(&mut self, vr: u32, value: f64) -> bool {
                    $crate::fmi::generated::on_stored!(self, vr, [$($ident),*], &mut s => s.set_real(value), false)
                }

                /// The numbers of an FMU state, in value-reference order (an Integer as its exact
                /// f64, a Boolean as 0 or 1).
                pub fn to_array(&self) -> [f64; Self::COUNT] {
                    [$(Stored::number(&self.$number).unwrap_or_default()),*]
                }

                /// The values of [`Values::to_array`]'s numbers (the Strings at their start
                /// values); `None` when an Integer is not an integer in range or a Boolean not 0
                /// or 1.
                pub fn from_array(a: &[f64; Self::COUNT]) -> Option<Self> {
                    let mut values = Self::default();
                    let mut numbers = a.iter();
                    $(if !values.$number.set_number(*numbers.next()?) {
                        return None;
                    })*
                    Some(values)
                }
            }

            impl $crate::fmi::ValueArray for Values {
                fn to_vec(&self) -> Vec<f64> {
                    self.to_array().to_vec()
                }

                fn restore_from(&mut self, values: &[f64]) -> bool {
                    match values.try_into().ok().and_then(Self::from_array) {
                        Some(restored) => {
                            *self = restored;
                            true
                        }
                        None => false,
                    }
                }

                fn count(&self) -> usize {
                    Self::COUNT
                }

                fn get_real(&self, vr: u32) -> Option<f64> {
                    self.get(vr)
                }

                fn set_real(&mut self, vr: u32, value: f64) -> bool {
                    self.set(vr, value)
                }

                fn get_integer(&self, vr: u32) -> Option<i32> {
                    $crate::fmi::generated::on_stored!(self, vr, [$($ident),*], &s => s.integer(), None)
                }

                fn set_integer(&mut self, vr: u32, value: i32) -> bool {
                    $crate::fmi::generated::on_stored!(self, vr, [$($ident),*], &mut s => s.set_integer(value), false)
                }

                fn get_boolean(&self, vr: u32) -> Option<bool> {
                    $crate::fmi::generated::on_stored!(self, vr, [$($ident),*], &s => s.boolean(), None)
                }

                fn set_boolean(&mut self, vr: u32, value: bool) -> bool {
                    $crate::fmi::generated::on_stored!(self, vr, [$($ident),*], &mut s => s.set_boolean(value), false)
                }

                fn get_string(&self, vr: u32) -> Option<&str> {
                    $crate::fmi::generated::on_stored!(self, vr, [$($ident),*], &s => s.string(), None)
                }

                fn set_string(&mut self, vr: u32, value: &str) -> bool {
                    $crate::fmi::generated::on_stored!(self, vr, [$($ident),*], &mut s => s.set_string(value), false)
                }

                fn strings(&self) -> Vec<String> {
                    vec![$(self.$string.clone()),*]
                }

                fn restore_strings(&mut self, strings: &[String]) -> bool {
                    let [$($string),*] = strings else {
                        return false;
                    };
                    $(self.$string.clone_from($string);)*
                    true
                }
            }

            /// A new instance's model, at its start values (for the registry).
            pub fn create() -> Box<dyn $crate::fmi::Model> {
                Box::new(<$model as Default>::default())
            }

            /// The model's hooks.
            #[path = $hooks]
            mod hooks;
            pub use hooks::*;
        }
    };
}

/// A registry of the models of the modules listed (each one of [`model_module!`]), in order:
/// `fmi2Instantiate` picks one by GUID. With `identifiers NAME;`, also their model identifiers.
macro_rules! registry {
    (
        $(#[$doc:meta])*
        registry $name:ident;
        identifiers $identifiers:ident;
        modules [$($($module:ident)::+),* $(,)?];
    ) => {
        $crate::fmi::generated::registry! {
            $(#[$doc])*
            registry $name;
            modules [$($($module)::+),*];
        }

        /// The model identifiers of the registry, in its order.
        pub const $identifiers: &[&str] = &[$($($module)::+::MODEL_IDENTIFIER),*];
    };
    (
        $(#[$doc:meta])*
        registry $name:ident;
        modules [$($($module:ident)::+),* $(,)?];
    ) => {
        $(#[$doc])*
        pub static $name: &[$crate::fmi::ModelFactory] = &[$(
            $crate::fmi::ModelFactory {
                info: &$($module)::+::INFO,
                create: $($module)::+::create,
            },
        )*];
    };
}

pub(crate) use {
    initial, model_module, on_stored, optional, registry, start_number, start_value, value_type,
};
