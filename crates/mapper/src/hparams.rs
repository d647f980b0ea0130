//! A Lightning checkpoint's `hyper_parameters`, checked against what mapit
//! runs.
//!
//! The tensor shapes fix the widths of the network, but not everything MIA
//! trained with: the BEV's extent and resolution and the preprocessing
//! (resize, padding, gravity alignment) are settings of the training
//! config, which Lightning's `save_hyperparameters(cfg)` pickles next to the
//! weights as an OmegaConf `DictConfig`. A checkpoint trained with other
//! values would load and run and predict nonsense, so the settings mapit
//! depends on are read here and compared: a setting that is absent (an
//! older or hand-made checkpoint, a plain `torch.save`) is not checked, one
//! that is present and different fails the load, naming the setting and
//! both values.
//!
//! The pickle VM keeps OmegaConf's classes opaque ([`Value::Object`]), so
//! the tree is walked by its pickled state: a `DictConfig` keeps its keys in
//! `_content`, a leaf (`AnyNode`, `IntegerNode`, …) its value in `_val`.
//! Plain dicts (Lightning's `dict(hparams)` without OmegaConf) are read too.

use std::fmt;

use crate::config::MapperConfig;
use crate::pickle::Value;
use crate::preprocess::PreprocessOptions;

/// One setting whose value in the checkpoint differs from mapit's.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Disagreement {
    /// The setting's path in the training config, e.g. `model.latent_dim`.
    pub setting: String,
    /// Its value in the checkpoint.
    pub checkpoint: String,
    /// The value mapit runs with.
    pub mapit: String,
}

/// Every setting that disagrees (at least one).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct HyperParameterMismatch(pub Vec<Disagreement>);

impl fmt::Display for HyperParameterMismatch {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "the checkpoint's hyper_parameters disagree with what mapit runs"
        )?;
        for d in &self.0 {
            write!(
                f,
                "\n  {}: {} in the checkpoint, {} in mapit",
                d.setting, d.checkpoint, d.mapit
            )?;
        }
        Ok(())
    }
}

/// A leaf value of the config.
#[derive(Debug, Clone, PartialEq)]
enum Scalar {
    Int(i64),
    Float(f64),
    Bool(bool),
    Text(String),
    /// Anything else (a list, `None`, an object): shown, never equal.
    Other(String),
}

impl Scalar {
    fn from_value(v: &Value) -> Option<Self> {
        Some(match v {
            Value::None => return None,
            Value::Int(i) => Self::Int(*i),
            Value::Float(x) => Self::Float(*x),
            Value::Bool(b) => Self::Bool(*b),
            Value::Str(s) => Self::Text(s.clone()),
            Value::List(l) => Self::Other(format!("a list of {}", l.borrow().len())),
            Value::Tuple(t) => Self::Other(format!("a tuple of {}", t.len())),
            _ => Self::Other("an object".into()),
        })
    }

    fn as_f64(&self) -> Option<f64> {
        match self {
            Self::Int(i) => Some(*i as f64),
            Self::Float(x) => Some(*x),
            _ => None,
        }
    }

    /// An OmegaConf interpolation (`${model.latent_dim}`) or the missing
    /// marker `???`: not a value this reader can resolve.
    fn is_unresolved(&self) -> bool {
        matches!(self, Self::Text(s) if s.contains("${") || s == "???")
    }
}

impl fmt::Display for Scalar {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Int(i) => write!(f, "{i}"),
            Self::Float(x) => write!(f, "{x}"),
            Self::Bool(b) => write!(f, "{b}"),
            Self::Text(s) => write!(f, "{s:?}"),
            Self::Other(s) => f.write_str(s),
        }
    }
}

/// The settings of a checkpoint's `hyper_parameters` that mapit depends on,
/// those the checkpoint names (with a value other than `None`): an index
/// into `SETTINGS` and the value.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct HyperParameters {
    values: Vec<(usize, Scalar)>,
}

/// What mapit runs for a setting, in the checkpoint's terms.
enum Expected {
    Count(usize),
    Number(f32),
    Flag(bool),
}

/// What mapit runs for a setting, from the architecture (the tensor
/// shapes) and the preprocessing.
type Runs = fn(&MapperConfig, &PreprocessOptions) -> Expected;

/// The settings read, as paths in MIA's training config, each with the
/// value mapit runs (gravity alignment is always on).
const SETTINGS: [(&str, Runs); 10] = [
    ("model.num_classes", |c, _| {
        Expected::Count(c.decoder.num_classes)
    }),
    ("model.latent_dim", |c, _| Expected::Count(c.latent_dim)),
    ("model.num_scale_bins", |c, _| {
        Expected::Count(c.num_scale_bins)
    }),
    ("model.z_max", |c, _| Expected::Number(c.bev.z_max)),
    ("model.x_max", |c, _| Expected::Number(c.bev.x_max)),
    ("model.pixel_per_meter", |c, _| {
        Expected::Number(c.bev.pixels_per_meter)
    }),
    ("data.resize_image", |_, o| Expected::Count(o.target_size)),
    ("data.pad_to_square", |_, o| Expected::Flag(o.pad_to_square)),
    ("data.rectify_pitch", |_, o| Expected::Flag(o.rectify_pitch)),
    ("data.gravity_align", |_, _| Expected::Flag(true)),
];

impl HyperParameters {
    /// Reads the settings from a checkpoint's unpickled root (the dict
    /// holding `hyper_parameters`); none when it has none.
    pub fn from_checkpoint(root: &Value) -> Self {
        let Some(hp) = root.get("hyper_parameters") else {
            return Self::default();
        };
        let values = SETTINGS
            .iter()
            .enumerate()
            .filter_map(|(i, (path, _))| {
                let node = path.split('.').try_fold(hp.clone(), |n, k| child(&n, k))?;
                Some((i, Scalar::from_value(&leaf(&node))?))
            })
            .collect();
        Self { values }
    }

    /// Whether the checkpoint said nothing mapit checks.
    pub fn is_empty(&self) -> bool {
        self.values.is_empty()
    }

    /// Compares every setting present with the architecture `config` (from
    /// the tensor shapes) and the preprocessing mapit runs (`options`, with
    /// gravity alignment always on).
    pub fn check(
        &self,
        config: &MapperConfig,
        options: &PreprocessOptions,
    ) -> Result<(), HyperParameterMismatch> {
        let mut wrong = Vec::new();
        for (i, found) in &self.values {
            if found.is_unresolved() {
                continue;
            }
            let (setting, runs) = SETTINGS[*i];
            let (same, mapit) = match runs(config, options) {
                Expected::Count(n) => (*found == Scalar::Int(n as i64), n.to_string()),
                Expected::Number(x) => (
                    found.as_f64() == Some(f64::from(x)),
                    Scalar::Float(f64::from(x)).to_string(),
                ),
                Expected::Flag(b) => (*found == Scalar::Bool(b), b.to_string()),
            };
            if !same {
                wrong.push(Disagreement {
                    setting: setting.to_string(),
                    checkpoint: found.to_string(),
                    mapit,
                });
            }
        }
        if wrong.is_empty() {
            Ok(())
        } else {
            Err(HyperParameterMismatch(wrong))
        }
    }
}

/// The pickled state of an opaque object, when it is a dict.
fn state(v: &Value) -> Option<Value> {
    match v {
        Value::Object(o) => match &o.borrow().state {
            Some(s @ Value::Dict(_)) => Some(s.clone()),
            _ => None,
        },
        _ => None,
    }
}

/// `node[key]`: a dict's item, a `DictConfig`'s `_content` item, or an
/// attribute of another object with a dict state.
fn child(node: &Value, key: &str) -> Option<Value> {
    match node {
        Value::Dict(_) => node.get(key),
        Value::Object(_) => {
            let s = state(node)?;
            match s.get("_content") {
                Some(content @ Value::Dict(_)) => content.get(key),
                _ => s.get(key),
            }
        }
        _ => None,
    }
}

/// A leaf node's value: an OmegaConf `ValueNode`'s `_val`, else the value.
fn leaf(node: &Value) -> Value {
    state(node)
        .and_then(|s| s.get("_val"))
        .unwrap_or_else(|| node.clone())
}
