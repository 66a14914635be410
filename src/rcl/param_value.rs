//! Parameter values as rcl types them (`rcl_yaml_param_parser/src/parse.c`, `get_value`).
//!
//! A `-p name:=value` value is YAML: a scalar or a flow sequence `[a, b]`. rcl types a
//! plain (unquoted) scalar as a bool if it is one of YAML 1.1's words (`true`/`yes`/`on`/
//! `y` and their negatives, in the cases rcl lists), else an integer if C's
//! `strtoll(.., 0)` reads all of it (so `0x10` is 16 and `010` is 8), else a double if
//! `strtod` reads all of it without overflow (`1e3`, `.5`, `inf`, `nan`, `.inf`), else a
//! string. Quoted scalars and `!!str x` are strings. A sequence takes the type of its
//! elements; rcl refuses mixed sequences, and so does this module, with one exception:
//! integers among doubles are taken as doubles (`[3, 1.5]` should not need to be
//! written `[3.0, 1.5]`; an all-integer `[3, 1]` stays an integer array, which
//! [`ParamValue::coerce_to`] turns into doubles for a double-array parameter).
//!
//! Parameter files are read with yaml_serde, whose plain scalars follow YAML 1.2's core
//! schema; [`from_yaml`] applies the same sequence rules. Two differences from rcl remain
//! there, both loud rather than silent: an unquoted `yes`/`on`/`no`/`off` is a string
//! (the parameter's type check then refuses it, naming the parameter), and `010` is ten.

use yaml_serde::Value as Y;

use crate::error::quote;

/// A parameter value with the types a ROS 2 parameter can have (byte arrays aside): the
/// one value type of arm8r, from a file or `-p` to the core's table (`arm8r::Params`)
/// and back out on the parameter services.
///
/// # Examples
/// ```
/// use arm8r::ParamValue;
/// let v = ParamValue::DoubleArray(vec![3.0, 1.0]);
/// assert_eq!(v.type_name(), "double_array");
/// assert_eq!(v.to_string(), "[3.0, 1.0]");
/// assert_eq!(ParamValue::String("tprr".into()).to_string(), "\"tprr\"");
/// ```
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
    /// `bool_array`
    BoolArray(Vec<bool>),
    /// `integer_array`
    IntegerArray(Vec<i64>),
    /// `double_array` (also an empty sequence, whose type YAML cannot tell)
    DoubleArray(Vec<f64>),
    /// `string_array`
    StringArray(Vec<String>),
}

impl ParamValue {
    /// The ROS 2 type name of this value.
    pub fn type_name(&self) -> &'static str {
        match self {
            Self::Bool(_) => "bool",
            Self::Integer(_) => "integer",
            Self::Double(_) => "double",
            Self::String(_) => "string",
            Self::BoolArray(_) => "bool_array",
            Self::IntegerArray(_) => "integer_array",
            Self::DoubleArray(_) => "double_array",
            Self::StringArray(_) => "string_array",
        }
    }

    /// Converts `self` to the type of `like`, where ROS users would expect it to work
    /// (an integer for a double, an integer array for a double array); `None` for any
    /// other change of type.
    ///
    /// # Examples
    /// ```
    /// use arm8r::rcl::ParamValue::*;
    /// assert_eq!(Integer(2).coerce_to(&Double(0.0)), Some(Double(2.0)));
    /// assert_eq!(IntegerArray(vec![2, 1]).coerce_to(&DoubleArray(vec![])), Some(DoubleArray(vec![2.0, 1.0])));
    /// assert_eq!(Double(2.0).coerce_to(&Integer(0)), None);
    /// ```
    pub fn coerce_to(self, like: &ParamValue) -> Option<ParamValue> {
        match (like, self) {
            (Self::Double(_), Self::Integer(i)) => Some(Self::Double(i as f64)),
            (Self::DoubleArray(_), Self::IntegerArray(a)) => {
                Some(Self::DoubleArray(a.into_iter().map(|i| i as f64).collect()))
            }
            (like, v) if std::mem::discriminant(like) == std::mem::discriminant(&v) => Some(v),
            _ => None,
        }
    }

    /// The value as an error message shows it: strings cut to a short prefix
    /// (`crate::error::quote`), arrays by their size, so a refusal never echoes a huge value.
    pub fn brief(&self) -> String {
        match self {
            Self::String(s) => format!("{:?}", quote(s)),
            Self::DoubleArray(a) if a.len() > 8 => format!("{} numbers", a.len()),
            Self::IntegerArray(a) if a.len() > 8 => format!("{} numbers", a.len()),
            Self::BoolArray(a) if a.len() > 8 => format!("{} values", a.len()),
            Self::StringArray(a) if a.len() > 8 => format!("{} strings", a.len()),
            other => other.to_string(),
        }
    }

    /// The value as a `yaml_serde::Value` (for a YAML-based parameter table).
    ///
    /// # Examples
    /// ```
    /// use arm8r::rcl::ParamValue;
    /// let y = ParamValue::DoubleArray(vec![3.0, 1.5]).to_yaml();
    /// assert_eq!(y, yaml_serde::from_str::<yaml_serde::Value>("[3.0, 1.5]").unwrap());
    /// ```
    pub fn to_yaml(&self) -> Y {
        fn seq<T: Clone + Into<Y>>(v: &[T]) -> Y {
            Y::Sequence(v.iter().cloned().map(Into::into).collect())
        }
        match self {
            Self::Bool(b) => Y::Bool(*b),
            Self::Integer(i) => Y::Number((*i).into()),
            Self::Double(d) => Y::Number((*d).into()),
            Self::String(s) => Y::String(s.clone()),
            Self::BoolArray(v) => seq(v),
            Self::IntegerArray(v) => seq(v),
            Self::DoubleArray(v) => seq(v),
            Self::StringArray(v) => seq(v),
        }
    }
}

impl std::fmt::Display for ParamValue {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Bool(b) => write!(f, "{b}"),
            Self::Integer(i) => write!(f, "{i}"),
            Self::Double(d) => write!(f, "{d}"),
            Self::String(s) => write!(f, "{s:?}"),
            Self::BoolArray(a) => write!(f, "{a:?}"),
            Self::IntegerArray(a) => write!(f, "{a:?}"),
            Self::DoubleArray(a) => write!(f, "{a:?}"),
            Self::StringArray(a) => write!(f, "{a:?}"),
        }
    }
}

/// An element while a sequence is being typed.
enum Elem {
    Bool(bool),
    Int(i64),
    Double(f64),
    Str(String),
}

fn elem_type(e: &Elem) -> &'static str {
    match e {
        Elem::Bool(_) => "bool",
        Elem::Int(_) => "integer",
        Elem::Double(_) => "double",
        Elem::Str(_) => "string",
    }
}

fn scalar(e: Elem) -> ParamValue {
    match e {
        Elem::Bool(b) => ParamValue::Bool(b),
        Elem::Int(i) => ParamValue::Integer(i),
        Elem::Double(d) => ParamValue::Double(d),
        Elem::Str(s) => ParamValue::String(s),
    }
}

/// Types a sequence as rcl does (one element type), integers among doubles as doubles.
fn sequence(items: Vec<Elem>) -> Result<ParamValue, String> {
    let Some(first) = items.first() else {
        return Ok(ParamValue::DoubleArray(Vec::new()));
    };
    let numeric = items
        .iter()
        .all(|e| matches!(e, Elem::Int(_) | Elem::Double(_)));
    if numeric && items.iter().any(|e| matches!(e, Elem::Double(_))) {
        return Ok(ParamValue::DoubleArray(
            items
                .iter()
                .map(|e| match e {
                    Elem::Int(i) => *i as f64,
                    Elem::Double(d) => *d,
                    _ => unreachable!("checked numeric"),
                })
                .collect(),
        ));
    }
    let kind = elem_type(first);
    if let Some(other) = items.iter().find(|e| elem_type(e) != kind) {
        return Err(format!(
            "a sequence must hold one type: found a {} among {kind}s",
            elem_type(other)
        ));
    }
    let mut out = match first {
        Elem::Bool(_) => ParamValue::BoolArray(Vec::new()),
        Elem::Int(_) => ParamValue::IntegerArray(Vec::new()),
        Elem::Double(_) => ParamValue::DoubleArray(Vec::new()),
        Elem::Str(_) => ParamValue::StringArray(Vec::new()),
    };
    for e in items {
        match (&mut out, e) {
            (ParamValue::BoolArray(v), Elem::Bool(b)) => v.push(b),
            (ParamValue::IntegerArray(v), Elem::Int(i)) => v.push(i),
            (ParamValue::DoubleArray(v), Elem::Double(d)) => v.push(d),
            (ParamValue::StringArray(v), Elem::Str(s)) => v.push(s),
            _ => unreachable!("checked one type"),
        }
    }
    Ok(out)
}

const TRUE_WORDS: &[&str] = &[
    "Y", "y", "yes", "Yes", "YES", "true", "True", "TRUE", "on", "On", "ON",
];
const FALSE_WORDS: &[&str] = &[
    "N", "n", "no", "No", "NO", "false", "False", "FALSE", "off", "Off", "OFF",
];
const INF_NAN_WORDS: &[&str] = &[
    ".nan", ".NaN", ".NAN", ".inf", ".Inf", ".INF", "+.inf", "+.Inf", "+.INF", "-.inf", "-.Inf",
    "-.INF",
];

/// C's `strtoll(s, &end, 0)` reading all of `s`: sign, then `0x` hex, `0` octal or
/// decimal; `None` if any character is left over or the value overflows.
fn strtoll_base0(s: &str) -> Option<i64> {
    let (neg, body) = match s.as_bytes().first()? {
        b'-' => (true, &s[1..]),
        b'+' => (false, &s[1..]),
        _ => (false, s),
    };
    let (radix, digits) = if let Some(h) = body.strip_prefix("0x").or(body.strip_prefix("0X")) {
        (16, h)
    } else if body.len() > 1 && body.starts_with('0') {
        (8, &body[1..])
    } else {
        (10, body)
    };
    if digits.is_empty() || !digits.chars().all(|c| c.is_digit(radix)) {
        return None;
    }
    let magnitude = i128::from_str_radix(digits, radix).ok()?;
    i64::try_from(if neg { -magnitude } else { magnitude }).ok()
}

/// C's `strtod` reading all of `s` without a range error (decimal forms, `inf`,
/// `infinity`, `nan`; hex floats are not read).
fn strtod_full(s: &str) -> Option<f64> {
    let v: f64 = s.parse().ok()?;
    let lower = s.trim_start_matches(['+', '-']).to_ascii_lowercase();
    let is_word = lower.starts_with("inf") || lower.starts_with("nan");
    if v.is_infinite() && !is_word {
        return None; // overflow: strtod sets ERANGE, so rcl keeps the text as a string
    }
    Some(v)
}

/// Types one plain (unquoted) scalar as rcl's `get_value` does.
fn plain_scalar(s: &str) -> Elem {
    if TRUE_WORDS.contains(&s) {
        return Elem::Bool(true);
    }
    if FALSE_WORDS.contains(&s) {
        return Elem::Bool(false);
    }
    if let Some(i) = strtoll_base0(s) {
        return Elem::Int(i);
    }
    if INF_NAN_WORDS.contains(&s) {
        let v = if s.to_ascii_lowercase().contains("nan") {
            f64::NAN
        } else if s.starts_with('-') {
            f64::NEG_INFINITY
        } else {
            f64::INFINITY
        };
        return Elem::Double(v);
    }
    match strtod_full(s) {
        Some(d) => Elem::Double(d),
        None => Elem::Str(s.to_string()),
    }
}

/// One scalar of a `-p` value: quoted → string, `!!str` → string, else rcl's typing.
fn cli_scalar(text: &str) -> Result<Elem, String> {
    let t = text.trim();
    if t.is_empty() {
        return Err("no value".into());
    }
    if t.starts_with('\'') || t.starts_with('"') {
        return yaml_serde::from_str::<String>(t)
            .map(Elem::Str)
            .map_err(|e| format!("bad quoted string {}: {e}", quote(t)));
    }
    if let Some(rest) = t.strip_prefix("!!str ") {
        return Ok(Elem::Str(rest.trim().to_string()));
    }
    if t.starts_with(['{', '[', '&', '*', '!', '|', '>', '@', '`'])
        || t.contains(": ")
        || t.ends_with(':')
    {
        return Err(format!(
            "'{}' is not a parameter value (a scalar or a flow sequence [a, b])",
            quote(t)
        ));
    }
    Ok(plain_scalar(t))
}

/// Splits a flow sequence's inside at top-level commas, respecting quotes.
fn split_flow(inner: &str) -> Result<Vec<&str>, String> {
    let (mut parts, mut start, mut quote) = (Vec::new(), 0, None::<char>);
    let mut chars = inner.char_indices().peekable();
    while let Some((i, c)) = chars.next() {
        match (quote, c) {
            (Some('"'), '\\') => {
                chars.next();
            }
            (Some(q), c) if c == q => {
                // '' inside single quotes is an escaped quote
                if q == '\'' && chars.peek().map(|(_, n)| *n) == Some('\'') {
                    chars.next();
                } else {
                    quote = None;
                }
            }
            (Some(_), _) => {}
            (None, '\'' | '"') => quote = Some(c),
            (None, '[' | ']' | '{' | '}') => {
                return Err("nested sequences and mappings are not parameter values".into())
            }
            (None, ',') => {
                parts.push(&inner[start..i]);
                start = i + 1;
            }
            _ => {}
        }
    }
    if quote.is_some() {
        return Err("unterminated quoted string".into());
    }
    parts.push(&inner[start..]);
    // YAML allows one trailing comma.
    if parts.len() > 1 && parts.last().is_some_and(|p| p.trim().is_empty()) {
        parts.pop();
    }
    if parts.len() == 1 && parts[0].trim().is_empty() {
        parts.clear();
    }
    Ok(parts)
}

/// Types the value side of `-p name:=value` as rcl does.
///
/// # Examples
/// ```
/// use arm8r::rcl::param_value::{parse_param_value, ParamValue};
/// assert_eq!(parse_param_value("on").unwrap(), ParamValue::Bool(true));
/// assert_eq!(parse_param_value("0x10").unwrap(), ParamValue::Integer(16));
/// assert_eq!(parse_param_value("'5'").unwrap(), ParamValue::String("5".into()));
/// assert_eq!(parse_param_value("[3, 1.5]").unwrap(), ParamValue::DoubleArray(vec![3.0, 1.5]));
/// assert!(parse_param_value("[1, true]").is_err());
/// ```
pub fn parse_param_value(text: &str) -> Result<ParamValue, String> {
    // launch_ros writes `-p name:={yaml.dump(value)}`, which ends in a document-end
    // marker ("true\n...\n"); libyaml reads past it, so do we.
    let t = text.trim();
    let t = t.strip_suffix("\n...").unwrap_or(t).trim();
    let t = t.strip_prefix("--- ").unwrap_or(t).trim();
    if let Some(inner) = t.strip_prefix('[') {
        let inner = inner
            .strip_suffix(']')
            .ok_or_else(|| format!("'{}': a sequence must end with ']'", quote(t)))?;
        let items = split_flow(inner)?
            .into_iter()
            .map(cli_scalar)
            .collect::<Result<Vec<_>, _>>()?;
        return sequence(items);
    }
    cli_scalar(t).map(scalar)
}

fn yaml_elem(v: &Y, name: &str) -> Result<Elem, String> {
    Ok(match v {
        Y::Bool(b) => Elem::Bool(*b),
        Y::Number(n) => match n.as_i64() {
            Some(i) => Elem::Int(i),
            // u64 beyond i64: rcl's strtoll overflows and strtod reads it.
            None => Elem::Double(n.as_f64().unwrap_or(f64::NAN)),
        },
        Y::String(s) => Elem::Str(s.clone()),
        Y::Null => return Err(format!("parameter '{name}' has no value")),
        Y::Sequence(_) | Y::Mapping(_) => {
            return Err(format!(
                "parameter '{name}': sequences may only hold scalars"
            ))
        }
        Y::Tagged(t) => return Err(format!("parameter '{name}': unsupported tag {}", t.tag)),
    })
}

/// Types a value from a parameter file: a scalar or a sequence of scalars.
///
/// # Examples
/// ```
/// use arm8r::rcl::param_value::{from_yaml, ParamValue};
/// let v: yaml_serde::Value = yaml_serde::from_str("[a, b]").unwrap();
/// assert_eq!(from_yaml(&v, "names").unwrap(), ParamValue::StringArray(vec!["a".into(), "b".into()]));
/// ```
pub fn from_yaml(v: &Y, name: &str) -> Result<ParamValue, String> {
    match v {
        Y::Sequence(items) => {
            let elems = items
                .iter()
                .map(|i| yaml_elem(i, name))
                .collect::<Result<Vec<_>, _>>()?;
            sequence(elems).map_err(|e| format!("parameter '{name}': {e}"))
        }
        Y::Mapping(_) => Err(format!("parameter '{name}': a mapping is not a value")),
        other => yaml_elem(other, name).map(scalar),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ParamValue::*;

    fn v(s: &str) -> ParamValue {
        parse_param_value(s).unwrap_or_else(|e| panic!("{s}: {e}"))
    }

    #[test]
    fn scalars_follow_rcl() {
        assert_eq!(v("true"), Bool(true));
        assert_eq!(v("Off"), Bool(false));
        assert_eq!(v("y"), Bool(true));
        assert_eq!(v("tRUE"), String("tRUE".into())); // not one of rcl's spellings
        assert_eq!(v("42"), Integer(42));
        assert_eq!(v("-0x1f"), Integer(-31));
        assert_eq!(v("010"), Integer(8)); // strtoll base 0: octal
        assert_eq!(v("08"), Double(8.0)); // not octal, so strtod reads it
        assert_eq!(v("-9223372036854775808"), Integer(i64::MIN));
        assert_eq!(v("9223372036854775808"), Double(9223372036854775808.0));
        assert_eq!(v("2.5"), Double(2.5));
        assert_eq!(v("1e3"), Double(1000.0));
        assert_eq!(v(".5"), Double(0.5));
        assert_eq!(v("-.inf"), Double(f64::NEG_INFINITY));
        assert!(matches!(v(".nan"), Double(d) if d.is_nan()));
        assert_eq!(v("1e999"), String("1e999".into())); // ERANGE
        assert_eq!(v("apf"), String("apf".into()));
        assert_eq!(v("urdf/arm8r.urdf"), String("urdf/arm8r.urdf".into()));
        assert_eq!(v("hello world"), String("hello world".into()));
        assert_eq!(v("\"true\""), String("true".into()));
        assert_eq!(v("'it''s'"), String("it's".into()));
        assert_eq!(v("!!str 12"), String("12".into()));
        // What launch_ros's yaml.dump gives.
        assert_eq!(v("true\n...\n"), Bool(true));
        assert_eq!(v("0.5\n...\n"), Double(0.5));
        assert_eq!(v("--- 3"), Integer(3));
    }

    #[test]
    fn sequences_have_one_type() {
        assert_eq!(v("[1, 2]"), IntegerArray(vec![1, 2]));
        assert_eq!(v("[1.0, 2, 3.5,]"), DoubleArray(vec![1.0, 2.0, 3.5]));
        assert_eq!(v("[yes, off]"), BoolArray(vec![true, false]));
        assert_eq!(v("['a,b', c]"), StringArray(vec!["a,b".into(), "c".into()]));
        assert_eq!(v("[]"), DoubleArray(vec![]));
        let e = parse_param_value("[1, x]").unwrap_err();
        assert!(e.contains("string") && e.contains("integer"), "{e}");
        assert!(parse_param_value("[[1], 2]").is_err());
        // A long value is quoted by its first 64 characters (a 120 kB one filled the
        // error line before).
        for long in [
            "[".repeat(120_000),
            format!("{}x", "[".repeat(119_999) + "]"),
            format!("{{{}", "a".repeat(120_000)),
        ] {
            let e = parse_param_value(&long).unwrap_err();
            assert!(
                e.len() < 300 && e.contains(" bytes)"),
                "{} bytes: {}",
                e.len(),
                &e[..200.min(e.len())]
            );
        }
        assert!(parse_param_value("[1, 2").is_err());
    }

    #[test]
    fn non_values_are_refused() {
        for bad in ["", "  ", "{a: 1}", "a: b", "key:", "&anchor x", "['open]"] {
            assert!(parse_param_value(bad).is_err(), "{bad:?}");
        }
    }

    #[test]
    fn file_values() {
        let y = |s: &str| yaml_serde::from_str::<Y>(s).unwrap();
        assert_eq!(from_yaml(&y("0.25"), "a").unwrap(), Double(0.25));
        assert_eq!(
            from_yaml(&y("[0, 0.5]"), "a").unwrap(),
            DoubleArray(vec![0.0, 0.5])
        );
        assert_eq!(from_yaml(&y("'x'"), "a").unwrap(), String("x".into()));
        let e = from_yaml(&y("[1, [2]]"), "goal").unwrap_err();
        assert!(e.contains("goal"), "{e}");
        let e = from_yaml(&y("~"), "goal").unwrap_err();
        assert!(e.contains("goal"), "{e}");
        assert!(from_yaml(&y("{a: 1}"), "goal").is_err());
    }

    #[test]
    fn to_yaml_round_trips_through_from_yaml() {
        for val in [
            Bool(true),
            Integer(-3),
            Double(0.5),
            String("s".into()),
            BoolArray(vec![true]),
            IntegerArray(vec![1, 2]),
            DoubleArray(vec![1.5, 2.0]),
            StringArray(vec!["a".into()]),
        ] {
            assert_eq!(from_yaml(&val.to_yaml(), "x").unwrap(), val);
        }
    }
}
