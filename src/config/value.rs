//! Parameter checks and declarations (the value type is rcl's, [`crate::rcl::ParamValue`]).

use crate::error::{quote, Error};
pub use crate::rcl::ParamValue;

/// A rule a parameter's value must keep, as generate_parameter_library's validators.
/// Numeric rules apply to doubles, integers and every element of a double array, `OneOf`
/// to strings. Doubles and the elements of double arrays must also be finite, whatever
/// their rules.
///
/// # Examples
/// ```
/// use arm8r::{Check, ParamValue};
/// assert!(Check::Positive.allows(&ParamValue::Double(0.5)));
/// assert!(!Check::Positive.allows(&ParamValue::Double(0.0)));
/// assert!(Check::Range { min: 1.0, max: 2.0 }.allows(&ParamValue::Integer(2)));
/// assert!(Check::OneOf(&["sim", "external"]).allows(&ParamValue::String("sim".into())));
/// let within = Check::Range { min: -1.0, max: 1.0 };
/// assert!(!within.allows(&ParamValue::DoubleArray(vec![0.5, 2.0]))); // element 1
/// assert_eq!(Check::AtMost(10000.0).to_string(), "≤ 10000");
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Check {
    /// `> 0`
    Positive,
    /// `≥ 0`
    NonNegative,
    /// `> x`
    GreaterThan(f64),
    /// `≥ x`
    AtLeast(f64),
    /// `≤ x`
    AtMost(f64),
    /// `min ≤ value ≤ max`
    Range {
        /// Smallest allowed value.
        min: f64,
        /// Largest allowed value.
        max: f64,
    },
    /// One of these strings.
    OneOf(&'static [&'static str]),
}

impl Check {
    /// Whether `value` keeps the rule (a value of a type the rule does not apply to never
    /// does, so a mistyped declaration fails its own default).
    pub fn allows(&self, value: &ParamValue) -> bool {
        match value {
            ParamValue::Double(d) => self.allows_number(*d),
            ParamValue::Integer(i) => self.allows_number(*i as f64),
            ParamValue::DoubleArray(a) => {
                !matches!(self, Check::OneOf(_)) && a.iter().all(|v| self.allows_number(*v))
            }
            ParamValue::String(s) => match self {
                Check::OneOf(allowed) => allowed.contains(&s.as_str()),
                _ => false,
            },
            ParamValue::Bool(_)
            | ParamValue::BoolArray(_)
            | ParamValue::IntegerArray(_)
            | ParamValue::StringArray(_) => false,
        }
    }

    fn allows_number(&self, v: f64) -> bool {
        match self {
            Check::Positive => v > 0.0,
            Check::NonNegative => v >= 0.0,
            Check::GreaterThan(x) => v > *x,
            Check::AtLeast(x) => v >= *x,
            Check::AtMost(x) => v <= *x,
            Check::Range { min, max } => *min <= v && v <= *max,
            Check::OneOf(_) => false,
        }
    }

    /// The error message for `value`, which the rule refused: for an array, the first
    /// element refused; a string only by a short prefix.
    fn refusal(&self, value: &ParamValue) -> String {
        match (self, value) {
            (Check::OneOf(allowed), ParamValue::String(s)) => {
                format!("'{}' is not one of: {}", quote(s), allowed.join(", "))
            }
            (_, ParamValue::DoubleArray(a)) => {
                match a.iter().enumerate().find(|(_, v)| !self.allows_number(**v)) {
                    Some((i, v)) => format!("element {i} must be {self}, got {v}"),
                    None => format!("must be {self}"),
                }
            }
            _ => format!("must be {self}, got {}", value.brief()),
        }
    }
}

impl std::fmt::Display for Check {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Check::Positive => write!(f, "> 0"),
            Check::NonNegative => write!(f, "≥ 0"),
            Check::GreaterThan(x) => write!(f, "> {x}"),
            Check::AtLeast(x) => write!(f, "≥ {x}"),
            Check::AtMost(x) => write!(f, "≤ {x}"),
            Check::Range { min, max } => write!(f, "in [{min}, {max}]"),
            Check::OneOf(allowed) => write!(f, "one of: {}", allowed.join(", ")),
        }
    }
}

/// One declared parameter: everything the table, its validation, the README and the
/// node's parameter descriptors know about it.
///
/// # Examples
/// ```
/// use arm8r::{Check, ParamValue, Params};
/// let spec = Params::spec("eps").unwrap();
/// assert_eq!((spec.unit, spec.checks), ("m", &[Check::Positive, Check::AtMost(1.0)][..]));
/// assert!(spec.validate(&ParamValue::Double(0.01)).is_ok());
/// let err = spec.validate(&ParamValue::Double(-1.0)).unwrap_err().to_string();
/// assert!(err.contains("eps") && err.contains("-1"), "{err}");
/// ```
#[derive(Debug, Clone)]
pub struct ParamSpec {
    /// Dotted name.
    pub name: &'static str,
    /// Default value (the study's, where it has one); it fixes the type.
    pub default: ParamValue,
    /// Unit of the value, or "" for none.
    pub unit: &'static str,
    /// Rules the value must keep (for an array, every element), whatever the other
    /// parameters are: no value is ever stored unchecked.
    pub checks: &'static [Check],
    /// What it means.
    pub description: &'static str,
    /// Only read at start-up (changing it at run time is refused).
    pub read_only: bool,
}

impl ParamSpec {
    /// Checks `value` (already of the declared type) against the rules; the error names
    /// the parameter and the value.
    pub fn validate(&self, value: &ParamValue) -> Result<(), Error> {
        match value {
            ParamValue::Double(v) if !v.is_finite() => {
                return Err(Error::config(self.name, format!("must be finite, got {v}")));
            }
            ParamValue::DoubleArray(a) => {
                if let Some((i, v)) = a.iter().enumerate().find(|(_, v)| !v.is_finite()) {
                    return Err(Error::config(
                        self.name,
                        format!("element {i} must be finite, got {v}"),
                    ));
                }
            }
            _ => {}
        }
        match self.checks.iter().find(|c| !c.allows(value)) {
            Some(c) => Err(Error::config(self.name, c.refusal(value))),
            None => Ok(()),
        }
    }

    /// The rules as text, e.g. "> 0, ≤ 10000", or "each in [-1, 1]" for an array; ""
    /// for none.
    pub fn checks_text(&self) -> String {
        let rules: Vec<String> = self.checks.iter().map(|c| c.to_string()).collect();
        let rules = rules.join(", ");
        match self.default {
            ParamValue::DoubleArray(_) if !rules.is_empty() => format!("each {rules}"),
            _ => rules,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn range_is_inclusive_and_its_message_names_the_bounds() {
        let spec = ParamSpec {
            name: "x",
            default: ParamValue::Double(1.0),
            unit: "",
            checks: &[Check::Range { min: 1.0, max: 2.0 }],
            description: "",
            read_only: false,
        };
        assert!(spec.validate(&ParamValue::Double(1.0)).is_ok());
        assert!(spec.validate(&ParamValue::Double(2.0)).is_ok());
        let e = spec.validate(&ParamValue::Double(2.5)).unwrap_err();
        assert_eq!(e.to_string(), "parameter 'x': must be in [1, 2], got 2.5");
        let e = spec.validate(&ParamValue::Double(f64::NAN)).unwrap_err();
        assert_eq!(e.to_string(), "parameter 'x': must be finite, got NaN");
    }

    #[test]
    fn a_rule_refuses_values_of_types_it_does_not_apply_to() {
        assert!(!Check::Positive.allows(&ParamValue::String("1".into())));
        assert!(!Check::OneOf(&["a"]).allows(&ParamValue::Double(1.0)));
        assert!(!Check::AtLeast(0.0).allows(&ParamValue::Bool(true)));
    }
}
