//! A pipeline file's filter calls → typed [`Filter`]s: which keyword
//! arguments each of MIA's functions takes, of which types, checked when the
//! pipeline is loaded rather than mid-run.

use super::columns::Column;
use super::functions::{FilterFn, Scalar};
use super::pipeline::Filter;

/// A keyword argument of a filter, as the pipeline file typed it.
///
/// Reading the file (MIA's YAML, in `mapit-config`) is not this crate's job;
/// what each function takes and what its arguments mean is.
#[derive(Debug, Clone, PartialEq)]
pub enum Arg {
    /// No value (`~`, or a key with nothing after it).
    Null,
    /// A boolean.
    Bool(bool),
    /// An integer.
    Int(i64),
    /// A float.
    Float(f64),
    /// A string.
    Str(String),
    /// A list.
    List(Vec<Arg>),
    /// Anything else (a mapping); its kind is named in messages.
    Other(&'static str),
}

impl Arg {
    fn type_name(&self) -> &'static str {
        match self {
            Arg::Null => "null",
            Arg::Bool(_) => "a boolean",
            Arg::Int(_) => "an integer",
            Arg::Float(_) => "a float",
            Arg::Str(_) => "a string",
            Arg::List(_) => "a list",
            Arg::Other(kind) => kind,
        }
    }
}

/// A filter call that cannot be used.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{message}")]
pub struct ArgError {
    /// The argument at fault; `None` when it is the call as a whole (an
    /// unknown function, a missing argument).
    pub key: Option<String>,
    /// What is wrong.
    pub message: String,
}

impl ArgError {
    fn of(key: &str, message: impl Into<String>) -> ArgError {
        ArgError {
            key: Some(key.to_owned()),
            message: message.into(),
        }
    }

    fn call(message: impl Into<String>) -> ArgError {
        ArgError {
            key: None,
            message: message.into(),
        }
    }
}

impl Filter {
    /// MIA's filter `function` with its keyword arguments, as
    /// `FilterPipeline` builds it: `name` labels the filter, every other key
    /// is a keyword of the function. A key that is not a known column, an
    /// unknown or missing keyword and MIA's stub filters are refused here,
    /// when the pipeline is loaded, rather than mid-run.
    pub fn from_call(function: &str, args: &[(String, Arg)]) -> Result<Filter, ArgError> {
        let mut a = Args {
            items: args,
            used: vec![false; args.len()],
        };
        let name = a.string("name")?;
        let column = |a: &mut Args, k: &str| -> Result<Column, ArgError> {
            let s = a
                .string(k)?
                .ok_or_else(|| ArgError::call(format!("missing `{k}`")))?;
            Column::from_name(&s).ok_or_else(|| ArgError::of(k, format!("unknown column {s:?}")))
        };
        let function_fn = match function {
            "value_missing_filter" => {
                let keys = a
                    .list("keys")?
                    .ok_or_else(|| ArgError::call("missing `keys`"))?;
                let keys = keys
                    .iter()
                    .map(|k| match k {
                        Scalar::Str(s) => Column::from_name(s)
                            .ok_or_else(|| ArgError::of("keys", format!("unknown column {s:?}"))),
                        other => Err(ArgError::of("keys", format!("{other:?} is not a column name"))),
                    })
                    .collect::<Result<Vec<_>, _>>()?;
                FilterFn::ValueMissing { keys }
            }
            "value_range_filter" => {
                let key = column(&mut a, "key")?;
                let from = a.number("from_v")?;
                let to = a.number("to_v")?;
                if from.is_none() && to.is_none() {
                    return Err(ArgError::call("needs `from_v`, `to_v` or both"));
                }
                FilterFn::ValueRange { key, from, to }
            }
            "value_in_list_filter" => {
                let key = column(&mut a, "key")?;
                let list = a.list("lst")?.ok_or_else(|| ArgError::call("missing `lst`"))?;
                let exclude = a.boolean("exclude")?.unwrap_or(false);
                FilterFn::ValueInList { key, list, exclude }
            }
            "date_filter" => {
                let year = |a: &mut Args, k: &str| -> Result<Option<i64>, ArgError> {
                    match a.number(k)? {
                        Some(y) if y.fract() == 0.0 && (1.0..=9999.0).contains(&y) => {
                            Ok(Some(y as i64))
                        }
                        Some(y) => Err(ArgError::of(k, format!("{y} is not a year"))),
                        None => Ok(None),
                    }
                };
                let from_year = year(&mut a, "from_year")?;
                let to_year = year(&mut a, "to_year")?;
                if from_year.is_none() && to_year.is_none() {
                    return Err(ArgError::call("needs `from_year`, `to_year` or both"));
                }
                FilterFn::Date { from_year, to_year }
            }
            "quality_score_filter" => {
                let from = a.number("from_score")?;
                let to = a.number("to_score")?;
                if from.is_none() && to.is_none() {
                    return Err(ArgError::call("needs `from_score`, `to_score` or both"));
                }
                FilterFn::QualityScore { from, to }
            }
            "angle_discrip_filter" | "loc_discrip_filter" => {
                let thresh = a
                    .number("thresh")?
                    .ok_or_else(|| ArgError::call("missing `thresh`"))?;
                let less_than = a.boolean("less_than")?.unwrap_or(true);
                if function == "angle_discrip_filter" {
                    FilterFn::AngleDiscrepancy { thresh, less_than }
                } else {
                    FilterFn::LocationDiscrepancy { thresh, less_than }
                }
            }
            "processing_fields_filter" => FilterFn::ProcessingFields,
            "sequence_sparsity_filter" => {
                return Err(ArgError::call(
                    "is a stub in MIA (returns None, the run would crash); spatial thinning is keyframe selection (crate::keyframes)",
                ))
            }
            "in_shape_filter" => {
                return Err(ArgError::call(
                    "needs a shape, so it is not a pipeline filter; use tiles::Polygon::contains",
                ))
            }
            other => return Err(ArgError::call(format!("unknown filter function {other:?}"))),
        };
        if let Some(k) = a.unused() {
            return Err(ArgError::of(k, format!("unexpected argument `{k}`")));
        }
        Ok(Filter {
            function: function_fn,
            name,
        })
    }
}

/// The arguments of one call, each to be taken once.
struct Args<'a> {
    items: &'a [(String, Arg)],
    used: Vec<bool>,
}

impl Args<'_> {
    fn take(&mut self, key: &str) -> Option<&Arg> {
        let i = self.items.iter().position(|(k, _)| k == key)?;
        self.used[i] = true;
        Some(&self.items[i].1)
    }
    fn unused(&self) -> Option<&str> {
        self.items
            .iter()
            .zip(&self.used)
            .find(|(_, u)| !**u)
            .map(|((k, _), _)| k.as_str())
    }
    fn wrong(key: &str, v: &Arg, expected: &str) -> ArgError {
        ArgError::of(
            key,
            format!("`{key}` is {} (expected {expected})", v.type_name()),
        )
    }
    fn string(&mut self, key: &str) -> Result<Option<String>, ArgError> {
        match self.take(key) {
            None | Some(Arg::Null) => Ok(None),
            Some(Arg::Str(s)) => Ok(Some(s.clone())),
            Some(v) => Err(Self::wrong(key, v, "a string")),
        }
    }
    fn number(&mut self, key: &str) -> Result<Option<f64>, ArgError> {
        match self.take(key) {
            None | Some(Arg::Null) => Ok(None),
            Some(Arg::Int(i)) => Ok(Some(*i as f64)),
            Some(Arg::Float(f)) if !f.is_nan() => Ok(Some(*f)),
            Some(v) => Err(Self::wrong(key, v, "a number")),
        }
    }
    fn boolean(&mut self, key: &str) -> Result<Option<bool>, ArgError> {
        match self.take(key) {
            None | Some(Arg::Null) => Ok(None),
            Some(Arg::Bool(b)) => Ok(Some(*b)),
            Some(v) => Err(Self::wrong(key, v, "a boolean")),
        }
    }
    fn list(&mut self, key: &str) -> Result<Option<Vec<Scalar>>, ArgError> {
        let items = match self.take(key) {
            None | Some(Arg::Null) => return Ok(None),
            Some(Arg::List(s)) => s,
            Some(v) => return Err(Self::wrong(key, v, "a list")),
        };
        items
            .iter()
            .map(|v| match v {
                Arg::Str(s) => Ok(Scalar::Str(s.clone())),
                Arg::Int(i) => Ok(Scalar::Num(*i as f64)),
                Arg::Float(f) => Ok(Scalar::Num(*f)),
                Arg::Bool(b) => Ok(Scalar::Bool(*b)),
                other => Err(ArgError::of(
                    key,
                    format!("`{key}` holds {}", other.type_name()),
                )),
            })
            .collect::<Result<Vec<_>, _>>()
            .map(Some)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn calls_are_checked_when_built() {
        let args = |a: &[(&str, Arg)]| -> Vec<(String, Arg)> {
            a.iter().map(|(k, v)| (k.to_string(), v.clone())).collect()
        };
        let f = Filter::from_call(
            "value_in_list_filter",
            &args(&[
                ("name", Arg::Str("camera_type_filter".into())),
                ("key", Arg::Str("camera_type".into())),
                (
                    "lst",
                    Arg::List(vec![Arg::Str("perspective".into()), Arg::Int(3)]),
                ),
            ]),
        )
        .unwrap();
        assert_eq!(f.to_string(), "value_in_list_filter:camera_type_filter");
        assert_eq!(
            f.function,
            FilterFn::ValueInList {
                key: Column::CameraType,
                list: vec![Scalar::Str("perspective".into()), Scalar::Num(3.0)],
                exclude: false
            }
        );
        for (function, a, key, needle) in [
            (
                "angle_discrip_filter",
                args(&[("thresh", Arg::Str("20".into()))]),
                Some("thresh"),
                "expected a number",
            ),
            ("angle_discrip_filter", args(&[]), None, "missing `thresh`"),
            (
                "date_filter",
                args(&[("from_year", Arg::Float(2017.5))]),
                Some("from_year"),
                "not a year",
            ),
            (
                "value_missing_filter",
                args(&[("keys", Arg::List(vec![Arg::Str("colour".into())]))]),
                Some("keys"),
                "unknown column",
            ),
            (
                "loc_discrip_filter",
                args(&[("thresh", Arg::Int(3)), ("less", Arg::Bool(true))]),
                Some("less"),
                "unexpected argument `less`",
            ),
            (
                "value_in_list_filter",
                args(&[
                    ("key", Arg::Str("model".into())),
                    ("lst", Arg::Other("a mapping")),
                ]),
                Some("lst"),
                "is a mapping",
            ),
            ("sequence_sparsity_filter", args(&[]), None, "stub"),
            ("no_such_filter", args(&[]), None, "unknown filter function"),
        ] {
            let e = Filter::from_call(function, &a).unwrap_err();
            assert_eq!(e.key.as_deref(), key, "{function}: {e}");
            assert!(e.message.contains(needle), "{function}: {e}");
        }
    }
}
