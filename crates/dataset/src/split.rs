//! The split file: which images of which place MIA's trainer uses for
//! training, validation and testing.
//!
//! The format is `{stage: {scene: [ids]}}`: a stage (`train`, `val`,
//! `test`), then a place (MIA's scene: the place's folder name), then image
//! ids. `mapit curate` writes one `split.json` per place and `splits.json`,
//! all places merged, at the dataset's root; the latter is what MIA's
//! `data.split` points at.
//!
//! # MIA's rules
//!
//! MIA's data module takes the file as it is and checks nothing, so a file
//! that breaks one of these rules crashes the trainer or silently loses
//! samples. [`Splits::check`] tests all of them:
//!
//! 1. **All three stages.** Training reads `train` and `val`; evaluation
//!    reads `test`.
//! 2. **Every place in every stage.** The data module looks each configured
//!    scene up in each stage, so a place listed in one stage must be listed
//!    in all three.
//! 3. **No empty list.** While packing a stage the data module takes the
//!    first sample of each list to learn the fields; an empty list (a place
//!    with no test images, say) is an `IndexError` in its `setup()`.
//! 4. **Integer ids.** The data module compares the integer prefix of each
//!    view name with the ids; an id written as a string matches nothing,
//!    and the image is silently dropped.
//! 5. **Every id on disk.** Each listed image must have its photo
//!    (`images/<id>_undistorted.jpg`) and both masks (`semantic_masks/` and
//!    `flood_fill/`), or loading it fails mid-epoch.
//! 6. **No id in two stages**: that would test on training data.
//!
//! The reader ([`Splits::parse`]) is lenient where the data module would
//! not be (string ids, missing stages) so that `mapit site` can show any
//! split file; [`Splits::check`] says what MIA would make of it.

use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::fmt;

use serde_json::Value;

/// The stages, in MIA's order.
pub const STAGES: [&str; 3] = ["train", "val", "test"];

/// A split file that does not parse, or is not `{stage: {scene: [ids]}}`.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("split file: {0}")]
pub struct SplitError(pub String);

/// A parsed split file.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Splits {
    /// stage → scene → ids, as listed (ids as text).
    lists: BTreeMap<String, BTreeMap<String, Vec<String>>>,
    /// Ids written as JSON strings, per (stage, scene), for rule 4.
    string_ids: BTreeMap<(String, String), usize>,
    /// scene → id → stage; later entries win.
    by_scene: HashMap<String, HashMap<String, String>>,
    /// Stage names in the order the file gives them.
    pub stages: Vec<String>,
}

impl Splits {
    /// Parses a split file. Ids may be JSON strings or integers.
    pub fn parse(bytes: &[u8]) -> Result<Splits, SplitError> {
        let err = SplitError;
        let root: Value = serde_json::from_slice(bytes).map_err(|e| err(e.to_string()))?;
        let stages = root
            .as_object()
            .ok_or_else(|| err("the top level is not an object {stage: {scene: [ids]}}".into()))?;
        let mut out = Splits::default();
        for (stage, scenes) in stages {
            out.stages.push(stage.clone());
            let scenes = scenes
                .as_object()
                .ok_or_else(|| err(format!("stage {stage:?} is not an object {{scene: [ids]}}")))?;
            for (scene, ids) in scenes {
                let ids = ids
                    .as_array()
                    .ok_or_else(|| err(format!("{stage}/{scene} is not a list of ids")))?;
                let mut list = Vec::with_capacity(ids.len());
                for id in ids {
                    let id = match id {
                        Value::String(s) => {
                            *out.string_ids
                                .entry((stage.clone(), scene.clone()))
                                .or_default() += 1;
                            s.clone()
                        }
                        Value::Number(n) if n.is_u64() || n.is_i64() => n.to_string(),
                        other => {
                            return Err(err(format!(
                                "{stage}/{scene}: id {other} is not a string or integer"
                            )))
                        }
                    };
                    list.push(id);
                }
                out.insert(stage, scene, list);
            }
        }
        Ok(out)
    }

    fn insert(&mut self, stage: &str, scene: &str, ids: Vec<String>) {
        let m = self.by_scene.entry(scene.to_owned()).or_default();
        for id in &ids {
            m.insert(id.clone(), stage.to_owned());
        }
        self.lists
            .entry(stage.to_owned())
            .or_default()
            .insert(scene.to_owned(), ids);
    }

    /// One place's split, from the ids of each of [`STAGES`].
    pub fn of_place(scene: &str, ids: &[Vec<u64>; 3]) -> Splits {
        let mut out = Splits::default();
        for (stage, ids) in STAGES.iter().zip(ids) {
            out.stages.push((*stage).to_owned());
            let mut ids = ids.clone();
            ids.sort_unstable();
            out.insert(stage, scene, ids.iter().map(u64::to_string).collect());
        }
        out
    }

    /// Adds another file's assignments (a place's own `split.json`);
    /// where both list an image or a place, `other` wins.
    pub fn merge(&mut self, other: Splits) {
        for st in &other.stages {
            if !self.stages.contains(st) {
                self.stages.push(st.clone());
            }
        }
        for (stage, scenes) in other.lists {
            for (scene, ids) in scenes {
                let n = other
                    .string_ids
                    .get(&(stage.clone(), scene.clone()))
                    .copied();
                match n {
                    Some(n) => self.string_ids.insert((stage.clone(), scene.clone()), n),
                    None => self.string_ids.remove(&(stage.clone(), scene.clone())),
                };
                self.insert(&stage, &scene, ids);
            }
        }
    }

    /// The stage of image `id` of `place`, if the file lists it.
    pub fn stage(&self, place: &str, id: &str) -> Option<&str> {
        self.by_scene.get(place)?.get(id).map(String::as_str)
    }

    /// The ids listed for `scene` in `stage`.
    pub fn ids(&self, stage: &str, scene: &str) -> Option<&[String]> {
        self.lists.get(stage)?.get(scene).map(Vec::as_slice)
    }

    /// The places the file lists, in any stage, sorted.
    pub fn scenes(&self) -> BTreeSet<&str> {
        self.lists
            .values()
            .flat_map(|s| s.keys().map(String::as_str))
            .collect()
    }

    /// The file as mapit writes it: pretty JSON with a final newline,
    /// stages and places sorted, ids as JSON integers (rule 4). An id that
    /// is not an integer is written as a string, and [`Splits::check`]
    /// reports it.
    pub fn to_json(&self) -> Vec<u8> {
        let mut root = serde_json::Map::new();
        for (stage, scenes) in &self.lists {
            let mut m = serde_json::Map::new();
            for (scene, ids) in scenes {
                let ids = ids
                    .iter()
                    .map(|id| match id.parse::<u64>() {
                        Ok(n) => Value::from(n),
                        Err(_) => Value::from(id.as_str()),
                    })
                    .collect();
                m.insert(scene.clone(), Value::Array(ids));
            }
            root.insert(stage.clone(), Value::Object(m));
        }
        let mut v = serde_json::to_vec_pretty(&Value::Object(root)).unwrap_or_default();
        v.push(b'\n');
        v
    }

    /// Everything in the file that MIA's trainer would trip over (the rules
    /// in the [module docs](self)); empty when it loads the file as it is.
    /// `has_sample(scene, id)` says whether the image and both masks of
    /// `id` are on disk.
    pub fn check(&self, has_sample: impl Fn(&str, &str) -> bool) -> Vec<SplitProblem> {
        let mut out = Vec::new();
        let scenes = self.scenes();
        for stage in STAGES {
            if !self.lists.contains_key(stage) {
                out.push(SplitProblem::MissingStage(stage));
            }
        }
        for (stage, listed) in &self.lists {
            for scene in &scenes {
                match listed.get(*scene) {
                    None if STAGES.contains(&stage.as_str()) => {
                        out.push(SplitProblem::MissingScene {
                            stage: stage.clone(),
                            scene: (*scene).to_owned(),
                        })
                    }
                    Some(ids) if ids.is_empty() => out.push(SplitProblem::Empty {
                        stage: stage.clone(),
                        scene: (*scene).to_owned(),
                    }),
                    _ => {}
                }
            }
        }
        let mut first_stage: HashMap<(&str, &str), &str> = HashMap::new();
        for (stage, listed) in &self.lists {
            for (scene, ids) in listed {
                let key = (stage.clone(), scene.clone());
                if let Some(&n) = self.string_ids.get(&key) {
                    out.push(SplitProblem::StringIds {
                        stage: stage.clone(),
                        scene: scene.clone(),
                        count: n,
                    });
                }
                for id in ids {
                    if id.parse::<u64>().is_err() {
                        out.push(SplitProblem::NotAnInteger {
                            scene: scene.clone(),
                            id: id.clone(),
                        });
                    } else if !has_sample(scene, id) {
                        out.push(SplitProblem::NotOnDisk {
                            scene: scene.clone(),
                            id: id.clone(),
                        });
                    }
                    match first_stage.get(&(scene.as_str(), id.as_str())) {
                        Some(&other) => out.push(SplitProblem::TwoStages {
                            scene: scene.clone(),
                            id: id.clone(),
                            stages: (other.to_owned(), stage.clone()),
                        }),
                        None => {
                            first_stage.insert((scene, id), stage);
                        }
                    }
                }
            }
        }
        out
    }
}

/// One way a split file breaks MIA's rules ([module docs](self)).
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum SplitProblem {
    /// Rule 1: a stage is missing.
    MissingStage(&'static str),
    /// Rule 2: a place listed elsewhere is not in this stage.
    MissingScene {
        /// The stage.
        stage: String,
        /// The place.
        scene: String,
    },
    /// Rule 3: an empty list.
    Empty {
        /// The stage.
        stage: String,
        /// The place.
        scene: String,
    },
    /// Rule 4: ids written as JSON strings.
    StringIds {
        /// The stage.
        stage: String,
        /// The place.
        scene: String,
        /// How many.
        count: usize,
    },
    /// Rule 4: an id that is not an integer at all.
    NotAnInteger {
        /// The place.
        scene: String,
        /// The id.
        id: String,
    },
    /// Rule 5: an id without its image or a mask.
    NotOnDisk {
        /// The place.
        scene: String,
        /// The id.
        id: String,
    },
    /// Rule 6: an id listed in two stages.
    TwoStages {
        /// The place.
        scene: String,
        /// The id.
        id: String,
        /// The two stages.
        stages: (String, String),
    },
}

impl fmt::Display for SplitProblem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SplitProblem::MissingStage(s) => write!(f, "no {s:?} stage"),
            SplitProblem::MissingScene { stage, scene } => {
                write!(f, "{stage}: place {scene:?} is not listed")
            }
            SplitProblem::Empty { stage, scene } => {
                write!(
                    f,
                    "{stage}/{scene}: empty list (MIA's data module cannot load it)"
                )
            }
            SplitProblem::StringIds {
                stage,
                scene,
                count,
            } => write!(
                f,
                "{stage}/{scene}: {count} ids are strings; MIA matches integers only"
            ),
            SplitProblem::NotAnInteger { scene, id } => {
                write!(f, "{scene}: id {id:?} is not an integer")
            }
            SplitProblem::NotOnDisk { scene, id } => {
                write!(f, "{scene}: image {id} lacks its photo or a mask")
            }
            SplitProblem::TwoStages { scene, id, stages } => write!(
                f,
                "{scene}: image {id} is in both {} and {}",
                stages.0, stages.1
            ),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn split_files_by_scene_and_id() {
        let s = Splits::parse(
            br#"{"train": {"lund": ["1", 2], "helsinki": ["3"]}, "val": {"lund": ["4"]}}"#,
        )
        .unwrap();
        assert_eq!(s.stage("lund", "1"), Some("train"));
        assert_eq!(s.stage("lund", "2"), Some("train"));
        assert_eq!(s.stage("lund", "4"), Some("val"));
        assert_eq!(s.stage("helsinki", "3"), Some("train"));
        assert_eq!(s.stage("helsinki", "1"), None);
        assert_eq!(s.stage("paris", "1"), None);
        assert_eq!(s.stages, vec!["train", "val"]);
        let mut m = s.clone();
        m.merge(Splits::parse(br#"{"test": {"lund": ["1"], "kotka": ["9"]}}"#).unwrap());
        assert_eq!(m.stage("lund", "1"), Some("test"));
        assert_eq!(m.stage("lund", "4"), Some("val"));
        assert_eq!(m.stage("kotka", "9"), Some("test"));
        assert_eq!(m.stages, vec!["train", "val", "test"]);
        for bad in [
            &b"[]"[..],
            br#"{"train": []}"#,
            br#"{"train": {"x": 1}}"#,
            br#"{"train": {"x": [null]}}"#,
            br#"{"train": {"x": [1.5]}}"#,
            b"{",
        ] {
            assert!(
                Splits::parse(bad).is_err(),
                "{}",
                String::from_utf8_lossy(bad)
            );
        }
    }

    #[test]
    fn a_file_mia_loads_has_no_problems_and_round_trips() {
        let s = Splits::of_place("lund", &[vec![5, 3], vec![7], vec![9]]);
        assert!(s.check(|_, _| true).is_empty());
        let text = String::from_utf8(s.to_json()).unwrap();
        let v: Value = serde_json::from_str(&text).unwrap();
        assert_eq!(
            v,
            serde_json::json!({"train": {"lund": [3, 5]}, "val": {"lund": [7]}, "test": {"lund": [9]}})
        );
        let back = Splits::parse(text.as_bytes()).unwrap();
        for stage in STAGES {
            assert_eq!(back.ids(stage, "lund"), s.ids(stage, "lund"));
        }
    }

    #[test]
    fn every_rule_broken_is_reported() {
        // The file of the issue: an empty test list.
        let s = Splits::parse(
            br#"{"train": {"monaco": [1, 2]}, "val": {"monaco": [3]}, "test": {"monaco": []}}"#,
        )
        .unwrap();
        assert_eq!(
            s.check(|_, _| true),
            vec![SplitProblem::Empty {
                stage: "test".into(),
                scene: "monaco".into()
            }]
        );
        let s = Splits::parse(
            br#"{"train": {"a": ["1", 2], "b": [3]}, "val": {"a": [2, 4]}, "extra": {"a": ["x"]}}"#,
        )
        .unwrap();
        let p = s.check(|_, id| id != "4");
        let has = |want: &SplitProblem| p.contains(want);
        assert!(has(&SplitProblem::MissingStage("test")), "{p:?}");
        assert!(has(&SplitProblem::MissingScene {
            stage: "val".into(),
            scene: "b".into()
        }));
        assert!(
            !p.iter()
                .any(|x| matches!(x, SplitProblem::MissingScene { stage, .. } if stage == "extra")),
            "stages MIA does not read need not list every place: {p:?}"
        );
        assert!(has(&SplitProblem::StringIds {
            stage: "train".into(),
            scene: "a".into(),
            count: 1
        }));
        assert!(has(&SplitProblem::NotAnInteger {
            scene: "a".into(),
            id: "x".into()
        }));
        assert!(has(&SplitProblem::NotOnDisk {
            scene: "a".into(),
            id: "4".into()
        }));
        assert!(p
            .iter()
            .any(|x| matches!(x, SplitProblem::TwoStages { id, .. } if id == "2")));
        for x in &p {
            assert!(!x.to_string().is_empty());
        }
    }
}
