//! The one XML text escaper, shared by the URDF writer and the SVG pictures.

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

#[cfg(test)]
mod tests {
    use super::escape;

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
