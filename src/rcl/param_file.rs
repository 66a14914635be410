//! Parameter files, wherever they are read (the node's `--params-file`, `arm8r simulate`
//! and `arm8r compare --config`, `Params::from_yaml_file`): one bounded reader
//! ([`read`]) and one check of the text ([`check_text`]) before any YAML parser sees it.
//! Every refusal names the file.

use std::io::Read;
use std::path::Path;

use crate::error::Error;

/// A parameter file is read whole; anything bigger than this is not one.
pub const MAX_BYTES: usize = 1 << 20;
/// Parameter files nest a few levels (`/**` → `ros__parameters` → `tprr` → value); the
/// YAML parser's own recursion limit is only found after it has worked through the whole
/// nest (40 s for 100,000 levels), so deeper text is refused before parsing.
pub const MAX_DEPTH: usize = 32;

/// Refuses text past [`MAX_BYTES`], nested past [`MAX_DEPTH`] (flow collections: `[`, `{`
/// outside quoted scalars and comments; block ones: a line's indentation and leading
/// `- `/`? ` indicators, which each open a level), or using an alias (`*name` where a
/// node starts): rcl refuses aliases too ("Will not support aliasing"), and one alias per
/// item of an anchored list of aliases is a "billion laughs" that expands a 600 kB file
/// to gigabytes. Every parameter file goes through this before a YAML parser sees it.
///
/// # Examples
/// ```
/// use arm8r::param_file::check_text;
/// assert!(check_text("/**:\n  ros__parameters:\n    goal: [1.0, 2.0]  # *ok\n").is_ok());
/// assert!(check_text("a: 2 * 3\nb: '*quoted'\n").is_ok());
/// let e = check_text("a: &x [1, 2]\nb: [*x, *x]\n").unwrap_err();
/// assert!(e.contains("alias") && e.contains("line 2"), "{e}");
/// assert!(check_text(&"[".repeat(40)).unwrap_err().contains("deeper than 32"));
/// ```
pub fn check_text(text: &str) -> Result<(), String> {
    if text.len() > MAX_BYTES {
        return Err(format!(
            "{} bytes; a parameter file has at most {MAX_BYTES}",
            text.len()
        ));
    }
    let too_deep = |line: usize| {
        Err(format!(
            "nested deeper than {MAX_DEPTH} levels at line {line}; refused before parsing"
        ))
    };
    let (mut flow, mut quote_char, mut prev) = (0usize, None::<char>, '\n');
    for (n, line) in text.lines().enumerate() {
        // The last character before `c` on this line that is not a space ('\n': none).
        let mut last_solid = '\n';
        if quote_char.is_none() {
            // Block levels: each takes at least one column of indentation, and compact
            // nested sequences ("- - - x") one indicator each.
            let lead = line
                .chars()
                .take_while(|c| matches!(c, ' ' | '-' | '?'))
                .filter(|c| *c != ' ')
                .count();
            let indent = line.len() - line.trim_start_matches(' ').len();
            if lead > MAX_DEPTH || indent > 8 * MAX_DEPTH {
                return too_deep(n + 1);
            }
        }
        prev = if quote_char.is_some() { prev } else { '\n' };
        let mut escaped = false;
        for c in line.chars() {
            match quote_char {
                Some('"') if escaped => escaped = false,
                Some('"') if c == '\\' => escaped = true,
                Some(q) if c == q => quote_char = None,
                Some(_) => {}
                None => match c {
                    '#' if prev.is_whitespace() || prev == '\n' => break,
                    // A quote opens a quoted scalar only where a scalar can start
                    // (a plain scalar may hold one: `don't`).
                    '\'' | '"'
                        if matches!(
                            prev,
                            '\n' | ' ' | '\t' | ':' | ',' | '[' | '{' | '-' | '?'
                        ) =>
                    {
                        quote_char = Some(c)
                    }
                    '[' | '{' => {
                        flow += 1;
                        if flow > MAX_DEPTH {
                            return too_deep(n + 1);
                        }
                    }
                    ']' | '}' => flow = flow.saturating_sub(1),
                    // An alias starts a node: at the line's start, or after `:`, `-`,
                    // `?`, `[`, `{` or `,` and a space (in a plain scalar, `2 * 3`, a
                    // `*` follows other text).
                    '*' if matches!(prev, '\n' | ' ' | '\t' | '[' | '{' | ',')
                        && matches!(last_solid, '\n' | ':' | '-' | '?' | '[' | '{' | ',') =>
                    {
                        return Err(format!(
                            "an alias (*name) at line {}: aliases are not supported in \
                             parameter files (rcl refuses them too); refused before parsing",
                            n + 1
                        ));
                    }
                    _ => {}
                },
            }
            if !c.is_whitespace() {
                last_solid = c;
            }
            prev = c;
        }
    }
    Ok(())
}

/// Reads the parameter file `path`, bounded: only a regular file (a FIFO with no writer
/// would block start-up forever, `/dev/zero` never ends), its size checked before
/// reading (at most [`MAX_BYTES`]), read through a limit in case it grows meanwhile,
/// UTF-8. Errors name the file. The text still has to pass [`check_text`] (the parsers
/// call it).
///
/// # Examples
/// ```
/// use arm8r::param_file::read;
/// let e = read("/dev/zero".as_ref()).unwrap_err().to_string();
/// assert!(e.starts_with("/dev/zero: not a regular file"), "{e}");
/// let e = read("no/such.yaml".as_ref()).unwrap_err().to_string();
/// assert!(e.contains("no/such.yaml"), "{e}");
/// ```
pub fn read(path: &Path) -> Result<String, Error> {
    let shown = path.display().to_string();
    let meta = std::fs::metadata(path).map_err(|e| Error::file(&shown, e))?;
    check_metadata(&meta).map_err(|e| Error::file(&shown, e))?;
    let file = std::fs::File::open(path).map_err(|e| Error::file(&shown, e))?;
    // The same file, still regular (not replaced between the two looks).
    let meta = file.metadata().map_err(|e| Error::file(&shown, e))?;
    check_metadata(&meta).map_err(|e| Error::file(&shown, e))?;
    let mut bytes = Vec::with_capacity(meta.len() as usize);
    file.take(MAX_BYTES as u64 + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| Error::file(&shown, e))?;
    if bytes.len() > MAX_BYTES {
        return Err(Error::file(
            &shown,
            format!(
                "grew past {MAX_BYTES} bytes while read; a parameter file has at most {MAX_BYTES}"
            ),
        ));
    }
    String::from_utf8(bytes).map_err(|e| {
        Error::file(
            &shown,
            format!("not UTF-8 text (byte {})", e.utf8_error().valid_up_to()),
        )
    })
}

fn check_metadata(meta: &std::fs::Metadata) -> Result<(), String> {
    if !meta.is_file() {
        let kind = if meta.is_dir() {
            "a directory"
        } else {
            "a FIFO, device or socket"
        };
        return Err(format!(
            "not a regular file ({kind}); a parameter file must be one, refused without reading"
        ));
    }
    if meta.len() > MAX_BYTES as u64 {
        return Err(format!(
            "{} bytes; a parameter file has at most {MAX_BYTES}, refused without reading",
            meta.len()
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn aliases_are_refused_wherever_a_node_starts_and_nowhere_else() {
        for text in [
            "a: *x\n",
            "- *x\n",
            "a: [1, *x]\n",
            "a: {k: *x}\n",
            "*x : 1\n",
            "? *x\n",
        ] {
            assert!(
                check_text(text).is_err_and(|e| e.contains("alias")),
                "{text:?}"
            );
        }
        for text in [
            "a: 2 * 3\n",
            "a: '*x'\n",
            "a: \"*x\"\n",
            "a: 1 # *x\n",
            "a: b*c\n",
            "a: &anchor 1\n",
        ] {
            assert!(check_text(text).is_ok(), "{text:?}");
        }
    }

    #[test]
    fn the_reader_refuses_fifos_devices_directories_and_big_files_without_reading() {
        let dir = std::env::temp_dir().join(format!("arm8r-param-file-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let big = dir.join("big.yaml");
        std::fs::write(&big, vec![b'#'; MAX_BYTES + 1]).unwrap();
        let e = read(&big).unwrap_err().to_string();
        assert!(
            e.starts_with(&format!("{}: 1048577 bytes", big.display())),
            "{e}"
        );
        let e = read(&dir).unwrap_err().to_string();
        assert!(e.contains("not a regular file (a directory)"), "{e}");
        let e = read("/dev/null".as_ref()).unwrap_err().to_string();
        assert!(e.contains("FIFO, device or socket"), "{e}");
        let ok = dir.join("ok.yaml");
        std::fs::write(&ok, "a: 1\n").unwrap();
        assert_eq!(read(&ok).unwrap(), "a: 1\n");
        std::fs::write(&ok, [b'a', b':', b' ', 0xff]).unwrap();
        assert!(read(&ok).unwrap_err().to_string().contains("not UTF-8"));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
