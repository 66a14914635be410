//! Parameter values and declarations.

/// A parameter value, with the types ROS 2 parameters use here.
#[derive(Debug, Clone, PartialEq)]
pub enum ParamValue {
    /// `bool`
    Bool(bool),
    /// `integer`
    Integer(i64),
    /// `double`
    Double(f64),
    /// `string`
    String(String),
    /// `double_array`
    DoubleArray(Vec<f64>),
}

impl ParamValue {
    /// The ROS 2 type name of this value.
    pub fn type_name(&self) -> &'static str {
        match self {
            ParamValue::Bool(_) => "bool",
            ParamValue::Integer(_) => "integer",
            ParamValue::Double(_) => "double",
            ParamValue::String(_) => "string",
            ParamValue::DoubleArray(_) => "double_array",
        }
    }

    /// Converts `self` to the type of `like`, where ROS users would expect it to work
    /// (an integer for a double, an integer array for a double array).
    pub(super) fn coerce_to(self, like: &ParamValue) -> Option<ParamValue> {
        match (like, self) {
            (ParamValue::Double(_), ParamValue::Integer(i)) => Some(ParamValue::Double(i as f64)),
            (ParamValue::Bool(_), v @ ParamValue::Bool(_))
            | (ParamValue::Integer(_), v @ ParamValue::Integer(_))
            | (ParamValue::Double(_), v @ ParamValue::Double(_))
            | (ParamValue::String(_), v @ ParamValue::String(_))
            | (ParamValue::DoubleArray(_), v @ ParamValue::DoubleArray(_)) => Some(v),
            _ => None,
        }
    }
}

impl std::fmt::Display for ParamValue {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ParamValue::Bool(b) => write!(f, "{b}"),
            ParamValue::Integer(i) => write!(f, "{i}"),
            ParamValue::Double(d) => write!(f, "{d}"),
            ParamValue::String(s) => write!(f, "{s:?}"),
            ParamValue::DoubleArray(a) => write!(f, "{a:?}"),
        }
    }
}

/// One declared parameter.
#[derive(Debug, Clone)]
pub struct ParamSpec {
    /// Dotted name.
    pub name: &'static str,
    /// Default value (the study's, where it has one).
    pub default: ParamValue,
    /// What it means, with its unit.
    pub description: &'static str,
    /// Only read at start-up (changing it at run time is refused).
    pub read_only: bool,
}
