//! rcl_interfaces (Jazzy) messages and service types the node serves or publishes, as
//! serde structs: the six parameter services, `/parameter_events` and `/rosout`.
//!
//! CDR is positional: every struct lists the fields of its `.msg`/`.srv` in order and
//! with the same types (checked against rcl_interfaces 2.0 on the `jazzy` branch, which
//! `rolling` has not changed). Bounded sequences (`FloatingPointRange[<=1]`) go on the
//! wire as plain sequences. Do not reorder.

use serde::{Deserialize, Serialize};

use crate::rcl::ParamValue;
use ros2_client::builtin_interfaces::Time;

/// rcl_interfaces/msg/ParameterType constants.
pub mod parameter_type {
    /// `PARAMETER_NOT_SET`
    pub const NOT_SET: u8 = 0;
    /// `PARAMETER_BOOL`
    pub const BOOL: u8 = 1;
    /// `PARAMETER_INTEGER`
    pub const INTEGER: u8 = 2;
    /// `PARAMETER_DOUBLE`
    pub const DOUBLE: u8 = 3;
    /// `PARAMETER_STRING`
    pub const STRING: u8 = 4;
    /// `PARAMETER_BYTE_ARRAY`
    pub const BYTE_ARRAY: u8 = 5;
    /// `PARAMETER_BOOL_ARRAY`
    pub const BOOL_ARRAY: u8 = 6;
    /// `PARAMETER_INTEGER_ARRAY`
    pub const INTEGER_ARRAY: u8 = 7;
    /// `PARAMETER_DOUBLE_ARRAY`
    pub const DOUBLE_ARRAY: u8 = 8;
    /// `PARAMETER_STRING_ARRAY`
    pub const STRING_ARRAY: u8 = 9;
}

/// rcl_interfaces/msg/ParameterValue.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ParameterValue {
    pub r#type: u8,
    pub bool_value: bool,
    pub integer_value: i64,
    pub double_value: f64,
    pub string_value: String,
    pub byte_array_value: Vec<u8>,
    pub bool_array_value: Vec<bool>,
    pub integer_array_value: Vec<i64>,
    pub double_array_value: Vec<f64>,
    pub string_array_value: Vec<String>,
}

impl ParameterValue {
    /// The message for `v`.
    pub fn from_value(v: &ParamValue) -> Self {
        use parameter_type as t;
        let mut m = Self::default();
        match v {
            ParamValue::Bool(b) => (m.r#type, m.bool_value) = (t::BOOL, *b),
            ParamValue::Integer(i) => (m.r#type, m.integer_value) = (t::INTEGER, *i),
            ParamValue::Double(d) => (m.r#type, m.double_value) = (t::DOUBLE, *d),
            ParamValue::String(s) => (m.r#type, m.string_value) = (t::STRING, s.clone()),
            ParamValue::BoolArray(a) => (m.r#type, m.bool_array_value) = (t::BOOL_ARRAY, a.clone()),
            ParamValue::IntegerArray(a) => {
                (m.r#type, m.integer_array_value) = (t::INTEGER_ARRAY, a.clone())
            }
            ParamValue::DoubleArray(a) => {
                (m.r#type, m.double_array_value) = (t::DOUBLE_ARRAY, a.clone())
            }
            ParamValue::StringArray(a) => {
                (m.r#type, m.string_array_value) = (t::STRING_ARRAY, a.clone())
            }
        }
        m
    }

    /// The value this message carries, or why it carries none arm8r can use
    /// (`NOT_SET`, a byte array, an unknown type code).
    pub fn to_value(&self) -> Result<ParamValue, String> {
        use parameter_type as t;
        Ok(match self.r#type {
            t::BOOL => ParamValue::Bool(self.bool_value),
            t::INTEGER => ParamValue::Integer(self.integer_value),
            t::DOUBLE => ParamValue::Double(self.double_value),
            t::STRING => ParamValue::String(self.string_value.clone()),
            t::BOOL_ARRAY => ParamValue::BoolArray(self.bool_array_value.clone()),
            t::INTEGER_ARRAY => ParamValue::IntegerArray(self.integer_array_value.clone()),
            t::DOUBLE_ARRAY => ParamValue::DoubleArray(self.double_array_value.clone()),
            t::STRING_ARRAY => ParamValue::StringArray(self.string_array_value.clone()),
            t::NOT_SET => return Err("no value given (type NOT_SET)".into()),
            t::BYTE_ARRAY => return Err("byte arrays are not used by arm8r".into()),
            other => return Err(format!("unknown parameter type {other}")),
        })
    }
}

/// The ParameterType code of `v`.
pub fn type_code(v: &ParamValue) -> u8 {
    ParameterValue::from_value(v).r#type
}

/// rcl_interfaces/msg/Parameter.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Parameter {
    pub name: String,
    pub value: ParameterValue,
}

/// rcl_interfaces/msg/FloatingPointRange.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct FloatingPointRange {
    pub from_value: f64,
    pub to_value: f64,
    pub step: f64,
}

/// rcl_interfaces/msg/IntegerRange.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct IntegerRange {
    pub from_value: i64,
    pub to_value: i64,
    pub step: u64,
}

/// rcl_interfaces/msg/ParameterDescriptor.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ParameterDescriptor {
    pub name: String,
    pub r#type: u8,
    pub description: String,
    pub additional_constraints: String,
    pub read_only: bool,
    pub dynamic_typing: bool,
    /// At most one.
    pub floating_point_range: Vec<FloatingPointRange>,
    /// At most one.
    pub integer_range: Vec<IntegerRange>,
}

/// rcl_interfaces/msg/ParameterEvent.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ParameterEvent {
    pub stamp: Time,
    /// The node's fully-qualified name.
    pub node: String,
    pub new_parameters: Vec<Parameter>,
    pub changed_parameters: Vec<Parameter>,
    pub deleted_parameters: Vec<Parameter>,
}

/// rcl_interfaces/msg/SetParametersResult.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct SetParametersResult {
    pub successful: bool,
    pub reason: String,
}

/// rcl_interfaces/msg/ListParametersResult.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct ListParametersResult {
    pub names: Vec<String>,
    pub prefixes: Vec<String>,
}

/// rcl_interfaces/msg/Log (`/rosout`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Log {
    pub stamp: Time,
    /// 10 debug, 20 info, 30 warn, 40 error, 50 fatal.
    pub level: u8,
    /// The logger name (`arm8r`, `left.arm8r`).
    pub name: String,
    pub msg: String,
    pub file: String,
    pub function: String,
    pub line: u32,
}

/// rcl_interfaces/srv/ListParameters request (`depth` 0 is `DEPTH_RECURSIVE`).
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct ListParametersRequest {
    pub prefixes: Vec<String>,
    pub depth: u64,
}

/// rcl_interfaces/srv/ListParameters response.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct ListParametersResponse {
    pub result: ListParametersResult,
}

/// rcl_interfaces/srv/GetParameters request.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct GetParametersRequest {
    pub names: Vec<String>,
}

/// rcl_interfaces/srv/GetParameters response.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct GetParametersResponse {
    pub values: Vec<ParameterValue>,
}

/// rcl_interfaces/srv/GetParameterTypes request.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct GetParameterTypesRequest {
    pub names: Vec<String>,
}

/// rcl_interfaces/srv/GetParameterTypes response.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct GetParameterTypesResponse {
    pub types: Vec<u8>,
}

/// rcl_interfaces/srv/SetParameters request (also SetParametersAtomically's).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct SetParametersRequest {
    pub parameters: Vec<Parameter>,
}

/// rcl_interfaces/srv/SetParameters response: one result per parameter.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct SetParametersResponse {
    pub results: Vec<SetParametersResult>,
}

/// rcl_interfaces/srv/SetParametersAtomically response: one result for all.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct SetParametersAtomicallyResponse {
    pub result: SetParametersResult,
}

/// rcl_interfaces/srv/DescribeParameters request.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct DescribeParametersRequest {
    pub names: Vec<String>,
}

/// rcl_interfaces/srv/DescribeParameters response.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct DescribeParametersResponse {
    pub descriptors: Vec<ParameterDescriptor>,
}

macro_rules! messages {
    ($($t:ty),* $(,)?) => { $(impl ros2_client::Message for $t {})* };
}

messages!(
    ParameterValue,
    Parameter,
    ParameterDescriptor,
    ParameterEvent,
    SetParametersResult,
    ListParametersResult,
    Log,
    ListParametersRequest,
    ListParametersResponse,
    GetParametersRequest,
    GetParametersResponse,
    GetParameterTypesRequest,
    GetParameterTypesResponse,
    SetParametersRequest,
    SetParametersResponse,
    SetParametersAtomicallyResponse,
    DescribeParametersRequest,
    DescribeParametersResponse,
);

impl Default for ParameterEvent {
    fn default() -> Self {
        Self {
            stamp: Time::ZERO,
            node: String::new(),
            new_parameters: Vec::new(),
            changed_parameters: Vec::new(),
            deleted_parameters: Vec::new(),
        }
    }
}

impl Default for Log {
    fn default() -> Self {
        Self {
            stamp: Time::ZERO,
            level: 0,
            name: String::new(),
            msg: String::new(),
            file: String::new(),
            function: String::new(),
            line: 0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_round_trip_and_odd_types_are_refused() {
        for v in [
            ParamValue::Bool(true),
            ParamValue::Integer(7),
            ParamValue::Double(-0.5),
            ParamValue::String("tprr".into()),
            ParamValue::BoolArray(vec![false]),
            ParamValue::IntegerArray(vec![1]),
            ParamValue::DoubleArray(vec![1.0, 2.0]),
            ParamValue::StringArray(vec!["a".into()]),
        ] {
            let m = ParameterValue::from_value(&v);
            assert_eq!(m.r#type, type_code(&v));
            assert_eq!(m.to_value().unwrap(), v);
        }
        let mut m = ParameterValue::default();
        assert!(m.to_value().unwrap_err().contains("NOT_SET"));
        m.r#type = parameter_type::BYTE_ARRAY;
        assert!(m.to_value().is_err());
        m.r#type = 42;
        assert!(m.to_value().unwrap_err().contains("42"));
    }

    /// The field order is the wire format: a ParameterValue with only `double_value`
    /// set must put the double after type (u8), bool and int64, CDR-aligned.
    #[test]
    fn cdr_layout_of_a_parameter_value() {
        let m = ParameterValue::from_value(&ParamValue::Double(1.5));
        let bytes = cdr_le(&m);
        // u8 type, bool, pad to 8, i64, f64: type at 0, double at 16.
        assert_eq!(bytes[0], parameter_type::DOUBLE);
        assert_eq!(&bytes[16..24], &1.5f64.to_le_bytes());
        // Five empty sequences follow the string (length 1: just the NUL).
        assert_eq!(&bytes[24..28], &1u32.to_le_bytes());
    }

    pub(crate) fn cdr_le<T: Serialize>(v: &T) -> Vec<u8> {
        let mut out = Vec::new();
        rustdds::serialization::to_writer_with_rep_id(
            &mut out,
            v,
            rustdds::RepresentationIdentifier::CDR_LE,
        )
        .unwrap();
        out
    }
}
