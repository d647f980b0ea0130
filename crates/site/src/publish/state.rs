//! What a run leaves for the next one, so that a rerun over a dataset of a
//! million images reads almost nothing: per place, a [`Fingerprint`] of
//! its inputs and what the site-wide pages need of it. A place whose
//! fingerprint is unchanged, under unchanged settings, is left as it is:
//! its pages, pictures and map data are neither rendered, read nor listed
//! again. Under changed settings but the same reader (the program), a
//! place whose inputs are unchanged keeps what was found in it (the
//! caller's findings, such as the class counts of its masks): only its
//! pages are made again. The record sits beside the [`MARKER`](super::MARKER), outside
//! the swept folders, and is written atomically after each place, so a
//! killed run resumes after the last place it finished; under new settings
//! it also keeps the findings of the places it had not reached yet
//! ([`SiteState::earlier`]), so a resumed run reads no more than an
//! unbroken one.

use std::collections::BTreeMap;
use std::path::Path;
use std::time::UNIX_EPOCH;

use mapit_core::fnv::Fnv1a;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

use super::disk::Disk;
use super::error::PublishError;
use super::output::Output;
use super::pictures::PictureSet;
use super::place::PlaceIndex;

/// The file, in the site's root, that records what the last run made.
pub const STATE_FILE: &str = ".mapit-site-state.json";

/// Bumped when the record's meaning changes, so an older record is
/// ignored rather than misread.
const STATE_VERSION: u32 = 2;

/// What a run made, for the next one. `T` is what the caller keeps per
/// place besides what the pages need (the CLI: the place's share of the
/// statistics and what it reported).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SiteState<T> {
    version: u32,
    /// A [`Fingerprint`] of everything every page depends on (title,
    /// settings, split names, the generator's version); when it changes
    /// every place is made again.
    pub settings: String,
    /// A [`Fingerprint`] of what read the places (the program): a place's
    /// findings (`T`) hold while it and the place's inputs are unchanged,
    /// whatever the settings.
    pub reader: String,
    /// Which pictures the places have; when it changes every picture is
    /// made again.
    pub pictures: PictureSet,
    /// The places by name.
    pub places: BTreeMap<String, PlaceRecord<T>>,
    /// Places recorded under other settings by the same reader that this
    /// run has not made again yet: their findings hold while their inputs
    /// are unchanged. Empty once a run finishes; what a run killed under
    /// new settings leaves for its resumption.
    #[serde(default = "BTreeMap::new", skip_serializing_if = "BTreeMap::is_empty")]
    pub earlier: BTreeMap<String, PlaceRecord<T>>,
}

/// One place as the last run left it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PlaceRecord<T> {
    /// A [`Fingerprint`] of the place's inputs.
    pub inputs: String,
    /// What the site-wide pages need of it.
    pub index: PlaceIndex,
    /// The caller's own record of it.
    pub extra: T,
}

impl<T> SiteState<T> {
    /// An empty record for a run under `settings`, by `reader`, that makes
    /// `pictures`.
    pub fn new(settings: String, reader: String, pictures: PictureSet) -> SiteState<T> {
        SiteState {
            version: STATE_VERSION,
            settings,
            reader,
            pictures,
            places: BTreeMap::new(),
            earlier: BTreeMap::new(),
        }
    }

    /// The record a run under `settings`, by `reader`, that makes
    /// `pictures` starts from, given the last run's (`None`: start afresh).
    /// Under the same settings the last record goes on (a killed run
    /// resumes); under others by the same reader its places, and what it
    /// had kept from still earlier settings, become [`Self::earlier`].
    pub fn resume(
        last: Option<SiteState<T>>,
        settings: String,
        reader: String,
        pictures: PictureSet,
    ) -> SiteState<T> {
        match last {
            Some(l) if l.settings == settings && l.reader == reader && l.pictures == pictures => l,
            Some(l) if l.reader == reader => {
                let mut next = SiteState::new(settings, reader, pictures);
                next.earlier = l.earlier;
                next.earlier.extend(l.places);
                next
            }
            _ => SiteState::new(settings, reader, pictures),
        }
    }

    /// The record of `name` from earlier settings, if its inputs are still
    /// `inputs`; taken out either way, since the place is about to be made
    /// under these settings.
    pub fn take_earlier(&mut self, name: &str, inputs: &str) -> Option<PlaceRecord<T>> {
        self.earlier.remove(name).filter(|r| r.inputs == inputs)
    }

    /// At the end of a run that saw the places `seen`: records of places
    /// that are gone are dropped, and nothing is left for later.
    pub fn finish(&mut self, seen: &[String]) {
        self.places.retain(|name, _| seen.contains(name));
        self.earlier.clear();
    }
}

/// A 64-bit FNV-1a digest of a place's inputs or of a site's settings:
/// texts, and files by size and modification time (which a file written in
/// place, or replaced by a rename, changes; and a folder's time changes
/// whenever a file is added, removed or renamed into it).
#[derive(Clone, Debug, Default)]
pub struct Fingerprint(Fnv1a);

impl Fingerprint {
    fn bytes(&mut self, bytes: &[u8]) {
        self.0.write(bytes);
    }

    /// Adds a text (with its length, so `ab`+`c` and `a`+`bc` differ).
    pub fn text(&mut self, s: &str) -> &mut Self {
        self.bytes(&(s.len() as u64).to_le_bytes());
        self.bytes(s.as_bytes());
        self
    }

    /// Adds a file or folder by path, size and modification time; a
    /// missing one counts as such.
    pub fn file(&mut self, disk: &dyn Disk, path: &Path) -> &mut Self {
        self.text(&path.to_string_lossy());
        match disk.stamp(path) {
            Some(s) => {
                let ns = s
                    .modified
                    .duration_since(UNIX_EPOCH)
                    .map(|d| d.as_nanos())
                    .unwrap_or(0);
                self.bytes(&s.len.to_le_bytes());
                self.bytes(&ns.to_le_bytes());
            }
            None => self.bytes(b"missing"),
        }
        self
    }

    /// The digest, as 16 hex digits.
    pub fn finish(&self) -> String {
        format!("{:016x}", self.0.finish())
    }
}

impl Output<'_> {
    /// The record the last run left, if there is one this version reads;
    /// the caller compares its settings with the run's.
    pub fn load_state<T: DeserializeOwned>(&self) -> Option<SiteState<T>> {
        let bytes = self.disk.read(&self.root().join(STATE_FILE)).ok()?;
        let state: SiteState<T> = serde_json::from_slice(&bytes).ok()?;
        (state.version == STATE_VERSION).then_some(state)
    }

    /// Writes the record for the next run, unless the file already holds
    /// it (a rerun that changes nothing writes nothing).
    pub fn save_state<T: Serialize>(&self, state: &SiteState<T>) -> Result<(), PublishError> {
        let path = self.root().join(STATE_FILE);
        let bytes = serde_json::to_vec(state).expect("the record serialises");
        if self.disk.read(&path).is_ok_and(|old| old == bytes) {
            return Ok(());
        }
        self.write(&path, &bytes)
    }
}

#[cfg(test)]
mod tests {
    use super::super::mem_disk::MemDisk;
    use super::*;

    #[test]
    fn a_record_is_read_back_and_written_only_when_it_changes() {
        let disk = MemDisk::default();
        let out = Output::claim(&disk, Path::new("/site")).unwrap();
        assert!(out.load_state::<u32>().is_none());
        let mut state = SiteState::new("a".into(), "r".into(), PictureSet::ForLinks);
        state.places.insert(
            "lund".into(),
            PlaceRecord {
                inputs: "1".into(),
                index: PlaceIndex::default(),
                extra: 7u32,
            },
        );
        out.save_state(&state).unwrap();
        assert_eq!(out.load_state::<u32>(), Some(state.clone()));
        disk.add(Path::new("/site/.mapit-site-state.json"), b"{not json");
        assert!(
            out.load_state::<u32>().is_none(),
            "a broken record is ignored"
        );
        out.save_state(&state).unwrap();
        let t = disk.modified(Path::new("/site/.mapit-site-state.json"));
        out.save_state(&state).unwrap();
        assert_eq!(
            disk.modified(Path::new("/site/.mapit-site-state.json")),
            t,
            "an unchanged record is not written again"
        );
    }

    fn record(inputs: &str, extra: u32) -> PlaceRecord<u32> {
        PlaceRecord {
            inputs: inputs.into(),
            index: PlaceIndex::default(),
            extra,
        }
    }

    /// A run under new settings killed after its first place, then run
    /// again: the second run keeps the first place and still has the
    /// findings of the others, though the record it resumed from was
    /// written under the new settings.
    #[test]
    fn a_killed_run_under_new_settings_keeps_the_findings_it_had_not_reached() {
        let disk = MemDisk::default();
        let out = Output::claim(&disk, Path::new("/site")).unwrap();
        let pictures = PictureSet::ForLinks;
        let mut old = SiteState::new("old".into(), "r".into(), pictures);
        for (name, inputs, found) in [("espoo", "e1", 1), ("lund", "l1", 2), ("turku", "t1", 3)] {
            old.places.insert(name.into(), record(inputs, found));
        }
        out.save_state(&old).unwrap();

        // The run under new settings makes espoo and is killed.
        let mut run = SiteState::resume(out.load_state(), "new".into(), "r".into(), pictures);
        assert!(run.places.is_empty());
        assert_eq!(run.take_earlier("espoo", "e1").map(|r| r.extra), Some(1));
        run.places.insert("espoo".into(), record("e1", 10));
        out.save_state(&run).unwrap();

        // Its resumption: espoo is done; lund still has its findings,
        // turku's inputs changed, so its findings no longer hold.
        let mut again: SiteState<u32> =
            SiteState::resume(out.load_state(), "new".into(), "r".into(), pictures);
        assert_eq!(again.places.get("espoo"), Some(&record("e1", 10)));
        assert_eq!(again.take_earlier("lund", "l1").map(|r| r.extra), Some(2));
        assert_eq!(again.take_earlier("turku", "t2"), None);
        assert_eq!(again.take_earlier("turku", "t1"), None, "taken once");

        // Settings changed again before the first change finished: what
        // was kept from the oldest settings carries over too.
        let third: SiteState<u32> =
            SiteState::resume(Some(run.clone()), "third".into(), "r".into(), pictures);
        assert_eq!(
            third.earlier.keys().collect::<Vec<_>>(),
            ["espoo", "lund", "turku"]
        );
        assert_eq!(
            third.earlier["espoo"],
            record("e1", 10),
            "the newest record wins"
        );

        // Another reader, or a finished run, keeps nothing from before.
        let other: SiteState<u32> =
            SiteState::resume(Some(run.clone()), "new2".into(), "r2".into(), pictures);
        assert!(other.places.is_empty() && other.earlier.is_empty());
        let mut done = run;
        done.finish(&["espoo".into()]);
        assert!(done.earlier.is_empty());
        out.save_state(&done).unwrap();
        assert!(
            !String::from_utf8(
                disk.read(Path::new("/site/.mapit-site-state.json"))
                    .unwrap()
            )
            .unwrap()
            .contains("earlier"),
            "a finished run's record has no earlier places"
        );
    }

    #[test]
    fn fingerprints_see_sizes_times_and_missing_files() {
        let disk = MemDisk::default();
        let p = Path::new("/data/lund/dump.json");
        let fp = |disk: &MemDisk| Fingerprint::default().file(disk, p).finish();
        let missing = fp(&disk);
        disk.add(p, b"{}");
        let one = fp(&disk);
        assert_ne!(one, missing);
        assert_eq!(fp(&disk), one);
        disk.add(p, b"{}");
        assert_ne!(fp(&disk), one, "a newer file");
        let mut a = Fingerprint::default();
        a.text("ab").text("c");
        let mut b = Fingerprint::default();
        b.text("a").text("bc");
        assert_ne!(a.finish(), b.finish());
    }
}
