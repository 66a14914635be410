//! XML text rules in one place: the escaper of the hand-written SVG pictures, and the
//! character filter the URDF writer applies before urdf-rs escapes the rest.

use std::borrow::Cow;

/// Escapes the five XML special characters and turns control characters (which XML 1.0
/// text cannot hold) into spaces; borrows when there is nothing to change.
pub(crate) fn escape(s: &str) -> Cow<'_, str> {
    if !s
        .chars()
        .any(|c| matches!(c, '&' | '<' | '>' | '"' | '\'') || c.is_control())
    {
        return Cow::Borrowed(s);
    }
    let mut out = String::with_capacity(s.len() + 8);
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            c if c.is_control() => out.push(' '),
            c => out.push(c),
        }
    }
    Cow::Owned(out)
}

/// Turns control characters (which XML 1.0 text cannot hold, and which attribute values
/// would turn into spaces anyway) into spaces; borrows when there is nothing to change.
pub(crate) fn printable(s: &str) -> Cow<'_, str> {
    if s.chars().any(char::is_control) {
        Cow::Owned(
            s.chars()
                .map(|c| if c.is_control() { ' ' } else { c })
                .collect(),
        )
    } else {
        Cow::Borrowed(s)
    }
}

#[cfg(test)]
mod tests {
    use super::{escape, printable};

    #[test]
    fn printable_replaces_only_control_characters() {
        assert!(matches!(
            printable("a<b"),
            std::borrow::Cow::Borrowed("a<b")
        ));
        assert_eq!(printable("a\u{7}b\tc\n"), "a b c ");
    }

    #[test]
    fn escapes_specials_and_control_characters() {
        assert!(matches!(
            escape("joint1"),
            std::borrow::Cow::Borrowed("joint1")
        ));
        assert_eq!(escape(r#"a<&>"'b"#), "a&lt;&amp;&gt;&quot;&apos;b");
        assert_eq!(escape("a\u{7}b"), "a b");
    }
}
