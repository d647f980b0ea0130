//! What a scalar means: quoted and block scalars are strings, a core tag
//! (`!!str`, `!!int`…) forces its type, and a plain scalar is resolved by
//! PyYAML's YAML 1.1 rules (`yes` is true, `017` octal, `1e3` a string).

use saphyr_parser::{ScalarStyle, Tag};

use super::tree::Value;

/// A scalar's value: quoted and block scalars are strings; a tag forces its
/// type; a plain scalar is resolved as PyYAML resolves it.
pub(super) fn scalar(text: &str, style: ScalarStyle, tag: Option<&Tag>) -> Result<Value, String> {
    if let Some(t) = tag {
        if !t.is_yaml_core_schema() {
            return Err(format!(
                "tag {t} is not supported (PyYAML's safe_load refuses it too)"
            ));
        }
        let want = t.suffix.as_str();
        return match want {
            "str" => Ok(Value::Str(text.to_owned())),
            "null" if is_null(text) => Ok(Value::Null),
            "bool" => bool_of(text)
                .map(Value::Bool)
                .ok_or_else(|| "is not a !!bool".into()),
            "int" if is_int(text) => int_of(text).map(Value::Int),
            "float" if is_float(text) || is_int(text) => float_of(text).map(Value::Float),
            "null" | "int" | "float" => Err(format!("is not a !!{want}")),
            _ => Err(format!("tag {t} is not supported")),
        };
    }
    if style != ScalarStyle::Plain {
        return Ok(Value::Str(text.to_owned()));
    }
    resolve_plain(text)
}

/// PyYAML's implicit resolution of a plain scalar (`yaml.SafeLoader`),
/// except dates, which stay strings as OmegaConf has them.
pub fn resolve_plain(t: &str) -> Result<Value, String> {
    if is_null(t) {
        return Ok(Value::Null);
    }
    if let Some(b) = bool_of(t) {
        return Ok(Value::Bool(b));
    }
    if is_float(t) {
        return float_of(t).map(Value::Float);
    }
    if is_int(t) {
        return int_of(t).map(Value::Int);
    }
    match t {
        // PyYAML resolves these to tags that safe_load cannot construct.
        "<<" => Err("a merge key `<<` where a value belongs".into()),
        "=" => Err("PyYAML's `value` tag, which safe_load refuses".into()),
        _ => Ok(Value::Str(t.to_owned())),
    }
}

fn is_null(t: &str) -> bool {
    matches!(t, "" | "~" | "null" | "Null" | "NULL")
}

fn bool_of(t: &str) -> Option<bool> {
    match t {
        "yes" | "Yes" | "YES" | "true" | "True" | "TRUE" | "on" | "On" | "ON" => Some(true),
        "no" | "No" | "NO" | "false" | "False" | "FALSE" | "off" | "Off" | "OFF" => Some(false),
        _ => None,
    }
}

fn strip_sign(t: &str) -> (bool, &str) {
    match t.as_bytes().first() {
        Some(b'-') => (true, &t[1..]),
        Some(b'+') => (false, &t[1..]),
        _ => (false, t),
    }
}

/// `s` is one or more bytes, each accepted by `ok`.
fn all1(s: &str, ok: impl Fn(u8) -> bool) -> bool {
    !s.is_empty() && s.bytes().all(ok)
}

fn digit_(b: u8) -> bool {
    b.is_ascii_digit() || b == b'_'
}

/// `[0-9][0-9_]*`
fn decimal(s: &str) -> bool {
    s.as_bytes().first().is_some_and(u8::is_ascii_digit) && s.bytes().all(digit_)
}

/// `(:[0-5]?[0-9])+` after the first part.
fn sexagesimal_tail(parts: &[&str]) -> bool {
    !parts.is_empty()
        && parts.iter().all(|p| {
            let b = p.as_bytes();
            match b.len() {
                1 => b[0].is_ascii_digit(),
                2 => (b'0'..=b'5').contains(&b[0]) && b[1].is_ascii_digit(),
                _ => false,
            }
        })
}

/// YAML 1.1's int: binary, octal (leading 0), decimal, hex, base 60.
fn is_int(t: &str) -> bool {
    let (_, s) = strip_sign(t);
    if let Some(d) = s.strip_prefix("0b") {
        return all1(d, |b| b == b'0' || b == b'1' || b == b'_');
    }
    if let Some(d) = s.strip_prefix("0x") {
        return all1(d, |b| b.is_ascii_hexdigit() || b == b'_');
    }
    if s == "0" {
        return true;
    }
    if let Some(d) = s.strip_prefix('0') {
        return all1(d, |b| (b'0'..=b'7').contains(&b) || b == b'_');
    }
    let parts: Vec<&str> = s.split(':').collect();
    let head = parts[0];
    let head_ok = head
        .as_bytes()
        .first()
        .is_some_and(|b| (b'1'..=b'9').contains(b))
        && head.bytes().all(digit_);
    head_ok && (parts.len() == 1 || sexagesimal_tail(&parts[1..]))
}

fn int_of(t: &str) -> Result<i64, String> {
    let clean: String = t.chars().filter(|&c| c != '_').collect();
    let (neg, s) = strip_sign(&clean);
    let out_of_range = || "is an integer out of range".to_string();
    let magnitude: i128 = if s == "0" {
        0
    } else if let Some(d) = s.strip_prefix("0b") {
        i128::from_str_radix(d, 2).map_err(|_| "is not a binary integer".to_string())?
    } else if let Some(d) = s.strip_prefix("0x") {
        i128::from_str_radix(d, 16).map_err(|_| "is not a hex integer".to_string())?
    } else if s.starts_with('0') {
        i128::from_str_radix(s, 8).map_err(|_| out_of_range())?
    } else {
        let mut v: i128 = 0;
        for part in s.split(':') {
            let d: i128 = part.parse().map_err(|_| out_of_range())?;
            v = v.checked_mul(60).ok_or_else(out_of_range)?;
            v = v.checked_add(d).ok_or_else(out_of_range)?;
        }
        v
    };
    let v = if neg { -magnitude } else { magnitude };
    i64::try_from(v).map_err(|_| out_of_range())
}

/// `([eE][-+][0-9]+)?` — PyYAML wants a signed exponent.
fn exponent_ok(e: &str) -> bool {
    if e.is_empty() {
        return true;
    }
    let Some(rest) = e.strip_prefix(['e', 'E']) else {
        return false;
    };
    let Some(digits) = rest.strip_prefix(['-', '+']) else {
        return false;
    };
    all1(digits, |b| b.is_ascii_digit())
}

/// `[0-9_]*` then an optional signed exponent.
fn fraction_and_exponent(s: &str) -> bool {
    let end = s.find(['e', 'E']).unwrap_or(s.len());
    s[..end].bytes().all(digit_) && exponent_ok(&s[end..])
}

/// YAML 1.1's float as PyYAML's resolver has it: a dot is required, an
/// exponent needs a sign, `.5` but not `-.5` nor `._`, base 60 (`1:30.5`), `.inf`,
/// `.nan`.
fn is_float(t: &str) -> bool {
    if matches!(t, ".nan" | ".NaN" | ".NAN") {
        return true;
    }
    let (_, s) = strip_sign(t);
    if matches!(s, ".inf" | ".Inf" | ".INF") {
        return true;
    }
    if let Some(f) = t.strip_prefix('.') {
        return f.as_bytes().first().is_some_and(u8::is_ascii_digit) && fraction_and_exponent(f);
    }
    let Some((int_part, frac)) = s.split_once('.') else {
        return false;
    };
    let parts: Vec<&str> = int_part.split(':').collect();
    if parts.len() == 1 {
        decimal(int_part) && fraction_and_exponent(frac)
    } else {
        decimal(parts[0]) && sexagesimal_tail(&parts[1..]) && frac.bytes().all(digit_)
    }
}

fn float_of(t: &str) -> Result<f64, String> {
    let clean: String = t
        .chars()
        .filter(|&c| c != '_')
        .collect::<String>()
        .to_lowercase();
    let (neg, s) = strip_sign(&clean);
    let sign = if neg { -1.0 } else { 1.0 };
    let bad = || "is not a float".to_string();
    if s == ".inf" {
        return Ok(sign * f64::INFINITY);
    }
    if s == ".nan" {
        return Ok(f64::NAN);
    }
    if s.contains(':') {
        let mut v = 0.0;
        for part in s.split(':') {
            v = v * 60.0 + part.parse::<f64>().map_err(|_| bad())?;
        }
        return Ok(sign * v);
    }
    s.parse::<f64>().map(|v| sign * v).map_err(|_| bad())
}
