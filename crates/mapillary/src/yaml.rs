//! A reader for the small YAML subset that MIA's filter-pipeline files use.
//!
//! Supported: block mappings and block sequences by indentation (spaces),
//! sequences of mappings (`- key: value` continuing on the following lines),
//! flow sequences of scalars (`[a, "b", 3]`), plain, single- and
//! double-quoted scalars, `#` comments, and PyYAML's YAML 1.1 resolution of
//! plain scalars (`True`/`False`/`yes`/`no`/`on`/`off` are booleans, `~` and
//! `null` are null, integers, floats with a dot, `.inf`, `.nan`). Anything
//! else (anchors, tags, block scalars, flow mappings, several documents, tab
//! indentation) is an error naming the line, never a silent misread.

/// A parsed YAML value.
#[derive(Debug, Clone, PartialEq)]
pub enum Yaml {
    /// `~`, `null`, or an empty value.
    Null,
    /// A boolean.
    Bool(bool),
    /// An integer.
    Int(i64),
    /// A float.
    Float(f64),
    /// A string.
    Str(String),
    /// A sequence.
    Seq(Vec<Yaml>),
    /// A mapping, in file order.
    Map(Vec<(String, Yaml)>),
}

impl Yaml {
    /// The value of `key` in a mapping.
    pub fn get(&self, key: &str) -> Option<&Yaml> {
        match self {
            Yaml::Map(m) => m.iter().find(|(k, _)| k == key).map(|(_, v)| v),
            _ => None,
        }
    }

    /// A short name of the value's type, for messages.
    pub fn type_name(&self) -> &'static str {
        match self {
            Yaml::Null => "null",
            Yaml::Bool(_) => "a boolean",
            Yaml::Int(_) => "an integer",
            Yaml::Float(_) => "a float",
            Yaml::Str(_) => "a string",
            Yaml::Seq(_) => "a sequence",
            Yaml::Map(_) => "a mapping",
        }
    }
}

/// A YAML syntax error (outside the supported subset, or malformed).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("YAML line {line}: {message}")]
pub struct YamlError {
    /// 1-based line number.
    pub line: usize,
    /// What is wrong.
    pub message: String,
}

#[derive(Debug, Clone)]
struct Line {
    no: usize,
    indent: usize,
    text: String,
}

fn err<T>(line: usize, message: impl Into<String>) -> Result<T, YamlError> {
    Err(YamlError {
        line,
        message: message.into(),
    })
}

/// Removes a `#` comment that is not inside quotes.
fn strip_comment(s: &str) -> &str {
    let (mut single, mut double) = (false, false);
    let mut prev_space = true;
    for (i, c) in s.char_indices() {
        match c {
            '\'' if !double => single = !single,
            '"' if !single => double = !double,
            '#' if !single && !double && prev_space => return &s[..i],
            _ => {}
        }
        prev_space = c == ' ';
    }
    s
}

/// Parses one YAML document of the supported subset.
pub fn parse(text: &str) -> Result<Yaml, YamlError> {
    let mut lines = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let no = i + 1;
        let body = strip_comment(raw).trim_end();
        if body.trim().is_empty() {
            continue;
        }
        let indent = body.len() - body.trim_start_matches(' ').len();
        if body[indent..].starts_with('\t') {
            return err(no, "tab indentation is not supported");
        }
        let t = body.trim();
        if t == "---" && lines.is_empty() {
            continue;
        }
        if t == "---" || t == "..." {
            return err(no, "several documents are not supported");
        }
        lines.push(Line {
            no,
            indent,
            text: t.to_owned(),
        });
    }
    if lines.is_empty() {
        return Ok(Yaml::Null);
    }
    let mut pos = 0;
    let indent = lines[0].indent;
    let v = parse_block(&mut lines, &mut pos, indent)?;
    if let Some(l) = lines.get(pos) {
        return err(l.no, "unexpected indentation");
    }
    Ok(v)
}

fn is_seq_item(t: &str) -> bool {
    t == "-" || t.starts_with("- ")
}

fn parse_block(lines: &mut Vec<Line>, pos: &mut usize, indent: usize) -> Result<Yaml, YamlError> {
    if is_seq_item(&lines[*pos].text) {
        parse_seq(lines, pos, indent)
    } else {
        parse_map(lines, pos, indent)
    }
}

fn parse_seq(lines: &mut Vec<Line>, pos: &mut usize, indent: usize) -> Result<Yaml, YamlError> {
    let mut items = Vec::new();
    while let Some(l) = lines.get(*pos) {
        if l.indent < indent {
            break;
        }
        if l.indent > indent {
            return err(l.no, "unexpected indentation in a sequence");
        }
        if !is_seq_item(&l.text) {
            break;
        }
        let no = l.no;
        let rest = l.text[1..].trim_start().to_owned();
        if rest.is_empty() {
            *pos += 1;
            match lines.get(*pos) {
                Some(n) if n.indent > indent => {
                    let ni = n.indent;
                    items.push(parse_block(lines, pos, ni)?);
                }
                _ => items.push(Yaml::Null),
            }
            continue;
        }
        // `- rest`: rest starts a nested block at its own column.
        let col = indent + (l.text.len() - rest.len());
        if is_seq_item(&rest) || split_key(&rest, no)?.is_some() {
            lines[*pos] = Line {
                no,
                indent: col,
                text: rest,
            };
            items.push(parse_block(lines, pos, col)?);
        } else {
            items.push(scalar_or_flow(&rest, no)?);
            *pos += 1;
        }
    }
    Ok(Yaml::Seq(items))
}

/// Splits `key: value` / `key:`; `None` when the text is not a mapping entry.
fn split_key(t: &str, no: usize) -> Result<Option<(String, String)>, YamlError> {
    let (key, rest) = if let Some(q) = t.strip_prefix('"') {
        let Some(end) = q.find('"') else {
            return err(no, "unterminated quoted key");
        };
        (q[..end].to_owned(), &q[end + 1..])
    } else if let Some(q) = t.strip_prefix('\'') {
        let Some(end) = q.find('\'') else {
            return err(no, "unterminated quoted key");
        };
        (q[..end].to_owned(), &q[end + 1..])
    } else {
        if t.starts_with('[') {
            return Ok(None);
        }
        let idx = t
            .find(": ")
            .or_else(|| t.ends_with(':').then(|| t.len() - 1));
        let Some(i) = idx else { return Ok(None) };
        (t[..i].trim_end().to_owned(), &t[i..])
    };
    let Some(value) = rest.strip_prefix(':') else {
        return Ok(None);
    };
    if !(value.is_empty() || value.starts_with(' ')) {
        return Ok(None);
    }
    Ok(Some((key, value.trim().to_owned())))
}

fn parse_map(lines: &mut Vec<Line>, pos: &mut usize, indent: usize) -> Result<Yaml, YamlError> {
    let mut entries: Vec<(String, Yaml)> = Vec::new();
    while let Some(l) = lines.get(*pos) {
        if l.indent < indent || (l.indent == indent && is_seq_item(&l.text)) {
            break;
        }
        if l.indent > indent {
            return err(l.no, "unexpected indentation in a mapping");
        }
        let no = l.no;
        let Some((key, value)) = split_key(&l.text, no)? else {
            return err(no, format!("expected `key: value`, found {:?}", l.text));
        };
        if entries.iter().any(|(k, _)| *k == key) {
            return err(no, format!("duplicate key {key:?}"));
        }
        *pos += 1;
        let v = if value.is_empty() {
            match lines.get(*pos) {
                Some(n) if n.indent > indent || (n.indent == indent && is_seq_item(&n.text)) => {
                    let ni = n.indent;
                    parse_block(lines, pos, ni)?
                }
                _ => Yaml::Null,
            }
        } else {
            scalar_or_flow(&value, no)?
        };
        entries.push((key, v));
    }
    Ok(Yaml::Map(entries))
}

fn scalar_or_flow(t: &str, no: usize) -> Result<Yaml, YamlError> {
    if let Some(inner) = t.strip_prefix('[') {
        let Some(inner) = inner.strip_suffix(']') else {
            return err(no, "flow sequence must close on the same line");
        };
        let mut items = Vec::new();
        for part in split_flow(inner, no)? {
            let p = part.trim();
            if p.is_empty() {
                continue;
            }
            if p.starts_with('[') || p.starts_with('{') {
                return err(no, "nested flow collections are not supported");
            }
            items.push(scalar(p, no)?);
        }
        return Ok(Yaml::Seq(items));
    }
    scalar(t, no)
}

fn split_flow(s: &str, no: usize) -> Result<Vec<String>, YamlError> {
    let mut parts = vec![String::new()];
    let (mut single, mut double) = (false, false);
    for c in s.chars() {
        match c {
            '\'' if !double => single = !single,
            '"' if !single => double = !double,
            ',' if !single && !double => {
                parts.push(String::new());
                continue;
            }
            _ => {}
        }
        if let Some(last) = parts.last_mut() {
            last.push(c);
        }
    }
    if single || double {
        return err(no, "unterminated quoted string");
    }
    Ok(parts)
}

fn scalar(t: &str, no: usize) -> Result<Yaml, YamlError> {
    if let Some(q) = t.strip_prefix('"') {
        let Some(body) = q.strip_suffix('"') else {
            return err(no, "unterminated double-quoted string");
        };
        let mut out = String::new();
        let mut chars = body.chars();
        while let Some(c) = chars.next() {
            if c != '\\' {
                out.push(c);
                continue;
            }
            match chars.next() {
                Some('n') => out.push('\n'),
                Some('t') => out.push('\t'),
                Some('\\') => out.push('\\'),
                Some('"') => out.push('"'),
                Some('/') => out.push('/'),
                Some('0') => out.push('\0'),
                other => return err(no, format!("unsupported escape \\{}", other.unwrap_or(' '))),
            }
        }
        return Ok(Yaml::Str(out));
    }
    if let Some(q) = t.strip_prefix('\'') {
        let Some(body) = q.strip_suffix('\'') else {
            return err(no, "unterminated single-quoted string");
        };
        return Ok(Yaml::Str(body.replace("''", "'")));
    }
    if let Some(c) = t.chars().next() {
        if "&*!|>{%@`".contains(c) {
            return err(
                no,
                format!("{t:?}: anchors, tags, block scalars and flow mappings are not supported"),
            );
        }
    }
    Ok(resolve_plain(t))
}

/// PyYAML's (YAML 1.1) resolution of a plain scalar.
fn resolve_plain(t: &str) -> Yaml {
    match t {
        "~" | "null" | "Null" | "NULL" => return Yaml::Null,
        "true" | "True" | "TRUE" | "yes" | "Yes" | "YES" | "on" | "On" | "ON" => {
            return Yaml::Bool(true)
        }
        "false" | "False" | "FALSE" | "no" | "No" | "NO" | "off" | "Off" | "OFF" => {
            return Yaml::Bool(false)
        }
        ".inf" | ".Inf" | ".INF" | "+.inf" | "+.Inf" | "+.INF" => {
            return Yaml::Float(f64::INFINITY)
        }
        "-.inf" | "-.Inf" | "-.INF" => return Yaml::Float(f64::NEG_INFINITY),
        ".nan" | ".NaN" | ".NAN" => return Yaml::Float(f64::NAN),
        _ => {}
    }
    let digits = t.strip_prefix(['-', '+']).unwrap_or(t);
    let clean: String = t.chars().filter(|&c| c != '_').collect();
    if !digits.is_empty()
        && digits.bytes().all(|b| b.is_ascii_digit() || b == b'_')
        && digits.as_bytes()[0] != b'_'
    {
        if let Ok(i) = clean.parse() {
            return Yaml::Int(i);
        }
    }
    // YAML 1.1 floats need a dot: "1e3" stays a string, "1.5e3" is a float.
    let looks_float = digits.contains('.')
        && digits
            .bytes()
            .all(|b| b.is_ascii_digit() || b"._eE+-".contains(&b))
        && digits.bytes().any(|b| b.is_ascii_digit());
    if looks_float {
        if let Ok(f) = clean.parse() {
            return Yaml::Float(f);
        }
    }
    Yaml::Str(t.to_owned())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nested_sequences_of_maps() {
        let y = parse(
            "top:\n  name: \"x\"  # a comment\n  list: \n    - a\n    - 'b''c'\n  items:\n    - f:\n        k: 1\n        m: [1, \"two\", 3.5]\n    - g:\n    - h: True\n      i: off\n  seq_same_indent:\n  - 1\n  - -2\n",
        )
        .unwrap();
        let top = y.get("top").unwrap();
        assert_eq!(top.get("name"), Some(&Yaml::Str("x".into())));
        assert_eq!(
            top.get("list"),
            Some(&Yaml::Seq(vec![
                Yaml::Str("a".into()),
                Yaml::Str("b'c".into())
            ]))
        );
        let Some(Yaml::Seq(items)) = top.get("items") else {
            panic!()
        };
        assert_eq!(
            items[0],
            Yaml::Map(vec![(
                "f".into(),
                Yaml::Map(vec![
                    ("k".into(), Yaml::Int(1)),
                    (
                        "m".into(),
                        Yaml::Seq(vec![
                            Yaml::Int(1),
                            Yaml::Str("two".into()),
                            Yaml::Float(3.5)
                        ])
                    )
                ])
            )])
        );
        assert_eq!(items[1], Yaml::Map(vec![("g".into(), Yaml::Null)]));
        assert_eq!(
            items[2],
            Yaml::Map(vec![
                ("h".into(), Yaml::Bool(true)),
                ("i".into(), Yaml::Bool(false))
            ])
        );
        assert_eq!(
            top.get("seq_same_indent"),
            Some(&Yaml::Seq(vec![Yaml::Int(1), Yaml::Int(-2)]))
        );
    }

    #[test]
    fn scalars_resolve_like_pyyaml() {
        assert_eq!(resolve_plain("1e3"), Yaml::Str("1e3".into()));
        assert_eq!(resolve_plain("1.5e3"), Yaml::Float(1500.0));
        assert_eq!(resolve_plain("2017"), Yaml::Int(2017));
        assert_eq!(resolve_plain("1_000"), Yaml::Int(1000));
        assert_eq!(resolve_plain("sm-g930v"), Yaml::Str("sm-g930v".into()));
        assert_eq!(
            resolve_plain("goprofusionfs1.04.01.80.00"),
            Yaml::Str("goprofusionfs1.04.01.80.00".into())
        );
        assert_eq!(resolve_plain("~"), Yaml::Null);
        assert_eq!(scalar("\"a#b\"", 1).unwrap(), Yaml::Str("a#b".into()));
        assert_eq!(
            parse("a: \"x # y\" # z").unwrap().get("a"),
            Some(&Yaml::Str("x # y".into()))
        );
    }

    #[test]
    fn unsupported_is_an_error_with_a_line() {
        for (text, line) in [
            ("a: &x 1", 1),
            ("a: 1\nb: |\n  text", 2),
            ("a:\n\t- 1", 2),
            ("a: 1\n  b: 2", 2),
            ("a: 1\na: 2", 2),
            ("a: [1, 2", 1),
            ("a: \"open", 1),
            ("a: 1\n---\nb: 2", 2),
            ("just text", 1),
        ] {
            let e = parse(text).unwrap_err();
            assert_eq!(e.line, line, "{text:?}: {e}");
        }
    }
}
