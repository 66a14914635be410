//! rcl_interfaces (Jazzy) messages and service types the node serves or publishes: the
//! six parameter services, `/parameter_events` and `/rosout`. They are ros2-client's own
//! (`ros2_client::rcl_interfaces`, `ros2_client::parameters::raw`, `ros2_client::log::Log`),
//! whose field lists match the `.msg`/`.srv` files in order and type (CDR is positional);
//! this module adds only the conversions to and from the one value type,
//! [`ParamValue`] ([`WireValue`]), and the empty messages ros2-client gives no `Default`
//! for. Where ros2-client differs from the `.msg` (`IntegerRange.step` is `int64`
//! there, `uint64` in rcl_interfaces: the same 8 bytes for every step this crate sends,
//! 0) and what it lacks: docs/rcl-layer.md.

use ros2_client::builtin_interfaces::Time;

use super::ParamValue;

pub use ros2_client::log::Log;
pub use ros2_client::parameters::raw::{
    FloatingPointRange, IntegerRange, Parameter, ParameterDescriptor, ParameterEvent,
    ParameterType, ParameterValue, SetParametersResult,
};
pub use ros2_client::rcl_interfaces::{
    DescribeParametersRequest, DescribeParametersResponse, GetParameterTypesRequest,
    GetParameterTypesResponse, GetParametersRequest, GetParametersResponse, ListParametersRequest,
    ListParametersResponse, ListParametersResult, SetParametersAtomicallyResponse,
    SetParametersRequest, SetParametersResponse,
};

/// A rcl_interfaces/msg/ParameterValue with no value (`NOT_SET`): what `get_parameters`
/// answers for an undeclared name.
pub fn not_set() -> ParameterValue {
    ParameterValue {
        ptype: ParameterType::NOT_SET,
        boolean_value: false,
        int_value: 0,
        double_value: 0.0,
        string_value: String::new(),
        byte_array: Vec::new(),
        bool_array: Vec::new(),
        int_array: Vec::new(),
        double_array: Vec::new(),
        string_array: Vec::new(),
    }
}

/// [`ParamValue`] to and from ros2-client's rcl_interfaces/msg/ParameterValue.
pub trait WireValue: Sized {
    /// The message for `v`.
    fn from_value(v: &ParamValue) -> Self;
    /// The value this message carries, or why it carries none this crate can use
    /// (`NOT_SET`, a byte array, an unknown type code).
    fn to_value(&self) -> Result<ParamValue, String>;
}

impl WireValue for ParameterValue {
    fn from_value(v: &ParamValue) -> Self {
        use ParameterType as t;
        let mut m = not_set();
        match v {
            ParamValue::Bool(b) => (m.ptype, m.boolean_value) = (t::BOOL, *b),
            ParamValue::Integer(i) => (m.ptype, m.int_value) = (t::INTEGER, *i),
            ParamValue::Double(d) => (m.ptype, m.double_value) = (t::DOUBLE, *d),
            ParamValue::String(s) => (m.ptype, m.string_value) = (t::STRING, s.clone()),
            ParamValue::BoolArray(a) => (m.ptype, m.bool_array) = (t::BOOL_ARRAY, a.clone()),
            ParamValue::IntegerArray(a) => (m.ptype, m.int_array) = (t::INTEGER_ARRAY, a.clone()),
            ParamValue::DoubleArray(a) => (m.ptype, m.double_array) = (t::DOUBLE_ARRAY, a.clone()),
            ParamValue::StringArray(a) => (m.ptype, m.string_array) = (t::STRING_ARRAY, a.clone()),
        }
        m
    }

    fn to_value(&self) -> Result<ParamValue, String> {
        use ParameterType as t;
        Ok(match self.ptype {
            t::BOOL => ParamValue::Bool(self.boolean_value),
            t::INTEGER => ParamValue::Integer(self.int_value),
            t::DOUBLE => ParamValue::Double(self.double_value),
            t::STRING => ParamValue::String(self.string_value.clone()),
            t::BOOL_ARRAY => ParamValue::BoolArray(self.bool_array.clone()),
            t::INTEGER_ARRAY => ParamValue::IntegerArray(self.int_array.clone()),
            t::DOUBLE_ARRAY => ParamValue::DoubleArray(self.double_array.clone()),
            t::STRING_ARRAY => ParamValue::StringArray(self.string_array.clone()),
            t::NOT_SET => return Err("no value given (type NOT_SET)".into()),
            t::BYTE_ARRAY => return Err("byte arrays are not parameter values here".into()),
            other => return Err(format!("unknown parameter type {other}")),
        })
    }
}

/// The ParameterType code of `v`.
pub fn type_code(v: &ParamValue) -> u8 {
    ParameterValue::from_value(v).ptype
}

/// An empty rcl_interfaces/msg/ParameterEvent for node `node` at `stamp`.
pub fn parameter_event(stamp: Time, node: &str) -> ParameterEvent {
    ParameterEvent {
        stamp,
        node: node.to_string(),
        new_parameters: Vec::new(),
        changed_parameters: Vec::new(),
        deleted_parameters: Vec::new(),
    }
}

/// An empty rcl_interfaces/msg/ParameterDescriptor for `name`.
pub fn descriptor(name: &str) -> ParameterDescriptor {
    ParameterDescriptor {
        name: name.to_string(),
        r#type: ParameterType::NOT_SET,
        description: String::new(),
        additional_constraints: String::new(),
        read_only: false,
        dynamic_typing: false,
        floating_point_range: Vec::new(),
        integer_range: Vec::new(),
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
            assert_eq!(m.ptype, type_code(&v));
            assert_eq!(m.to_value().unwrap(), v);
        }
        let mut m = not_set();
        assert!(m.to_value().unwrap_err().contains("NOT_SET"));
        m.ptype = ParameterType::BYTE_ARRAY;
        assert!(m.to_value().is_err());
        m.ptype = 42;
        assert!(m.to_value().unwrap_err().contains("42"));
    }

    /// The field order is the wire format: a ParameterValue with only `double_value`
    /// set must put the double after type (u8), bool and int64, CDR-aligned.
    #[test]
    fn cdr_layout_of_a_parameter_value() {
        let m = ParameterValue::from_value(&ParamValue::Double(1.5));
        let bytes = cdr_le(&m);
        // u8 type, bool, pad to 8, i64, f64: type at 0, double at 16.
        assert_eq!(bytes[0], ParameterType::DOUBLE);
        assert_eq!(&bytes[16..24], &1.5f64.to_le_bytes());
        // Five empty sequences follow the string (length 1: just the NUL).
        assert_eq!(&bytes[24..28], &1u32.to_le_bytes());
    }

    pub(crate) fn cdr_le<T: serde::Serialize>(v: &T) -> Vec<u8> {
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
