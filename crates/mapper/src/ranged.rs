//! Loading a checkpoint that is not here yet, by byte ranges.
//!
//! MIA's released Lightning `.ckpt` keeps the optimizer state (Adam's two
//! moments, twice the weights again) next to the state_dict, in one stored
//! ZIP archive. A reader that has only the file's URL needs neither that
//! state nor a copy of the whole file: it needs the end of the archive (the
//! central directory), `data.pkl`, and the storages the state_dict points
//! to — and of those only the storages of tensors the architecture reads:
//! MIA's old confidence head ([`crate::spec::LEGACY_TENSORS`]) and any
//! other unused tensor are never fetched, and a checkpoint whose
//! `hyper_parameters` disagree with mapit fails before its storages are.
//! [`RangedCheckpoint`] says which byte ranges to fetch, in three
//! rounds, and builds the [`Weights`] from what it is given. It does no I/O:
//! the CLI fetches the ranges with HTTP `Range` requests, the browser app
//! with `fetch`, and a test from a byte slice.
//!
//! Storages are fetched entry by entry (local header, data, padding), and
//! adjacent entries are merged into one range of at most
//! [`MAX_RANGE_BYTES`], so the whole state_dict of MIA's ViT-B arrives in a
//! few dozen requests and the optimizer's storages in none.

use std::collections::{BTreeMap, HashMap};
use std::ops::Range;
use std::rc::Rc;

use mapit_core::zip::{self, Directory, EntryInfo, Tail};

use crate::pickle::TensorRef;
use crate::weights::checkpoint::{self, find_pickle, storage_entry};
use crate::weights::select::Used;
use crate::weights::source::Source;
use crate::weights::{Weights, WeightsError};

/// How much of the end of the file the first request asks for: the end
/// records and, for small archives, the whole central directory.
pub const FIRST_TAIL_BYTES: u64 = 8 * 1024;

/// The largest range asked for at once (a single entry may be larger).
pub const MAX_RANGE_BYTES: u64 = 16 * 1024 * 1024;

#[derive(Debug)]
enum Round {
    /// Reading back from the end until the central directory is whole.
    Directory,
    /// Fetching `data.pkl`.
    Pickle,
    /// Fetching the state_dict's storages.
    Storages,
    /// Everything needed is here.
    Done,
}

/// A checkpoint being read range by range: ask [`wanted`](Self::wanted),
/// fetch those ranges, hand each to [`supply`](Self::supply) (or a 206
/// answer to [`supply_answer`](Self::supply_answer)), repeat until
/// [`is_complete`](Self::is_complete), then [`finish`](Self::finish).
#[derive(Debug)]
pub struct RangedCheckpoint {
    file_len: u64,
    round: Round,
    wanted: Vec<Range<u64>>,
    /// The file's last bytes read so far, from `tail_start` to the end.
    tail: Vec<u8>,
    tail_start: u64,
    /// Each entry by name (the last of a name, as a whole-file read finds
    /// it) with its extent in the file: local header to the next entry.
    entries: HashMap<String, (EntryInfo, Range<u64>)>,
    prefix: String,
    /// The state_dict's views that the architecture reads (known after
    /// `data.pkl` is in).
    used: Option<Used<Rc<TensorRef>>>,
    /// The storage keys the state_dict references, sorted, once each.
    keys: Vec<String>,
    state_dict_bytes: u64,
    /// Fetched ranges of the current round, by start offset.
    fetched: BTreeMap<u64, Vec<u8>>,
    storages: HashMap<String, Vec<u8>>,
    transferred: u64,
}

impl RangedCheckpoint {
    /// Starts reading a checkpoint of `file_len` bytes (from `Content-Range`
    /// or `Content-Length`).
    pub fn new(file_len: u64) -> Self {
        let start = file_len.saturating_sub(FIRST_TAIL_BYTES);
        Self {
            file_len,
            round: Round::Directory,
            wanted: std::iter::once(start..file_len).collect(),
            tail: Vec::new(),
            tail_start: file_len,
            entries: HashMap::new(),
            prefix: String::new(),
            used: None,
            keys: Vec::new(),
            state_dict_bytes: 0,
            fetched: BTreeMap::new(),
            storages: HashMap::new(),
            transferred: 0,
        }
    }

    /// Starts from the 206 answer to [`first_range_header`]: its
    /// `Content-Range` gives the file's length, its body the first range.
    pub fn from_first_answer(
        content_range: Option<&str>,
        body: Vec<u8>,
    ) -> Result<Self, WeightsError> {
        let (got, total) = content_range.and_then(parse_content_range).ok_or_else(|| {
            WeightsError::Ranged("a partial answer without a usable Content-Range".into())
        })?;
        let mut r = Self::new(total);
        r.supply_answer(got.clone(), content_range, body)?;
        Ok(r)
    }

    /// The byte ranges (half-open) to fetch before the next step; empty once
    /// everything is in. Every range lies inside the file.
    pub fn wanted(&self) -> &[Range<u64>] {
        &self.wanted
    }

    /// Whether everything needed has been supplied.
    pub fn is_complete(&self) -> bool {
        matches!(self.round, Round::Done)
    }

    /// The checkpoint's length in bytes.
    pub fn file_len(&self) -> u64 {
        self.file_len
    }

    /// Bytes handed to [`supply`](Self::supply) so far.
    pub fn transferred(&self) -> u64 {
        self.transferred
    }

    /// The bytes of the storage entries the state_dict references (known
    /// after `data.pkl` is in; 0 before): what a progress bar's total is
    /// mostly made of.
    pub fn state_dict_bytes(&self) -> u64 {
        self.state_dict_bytes
    }

    /// A 206 answer to the request for `want`: its `Content-Range` must
    /// name exactly that range of this file.
    pub fn supply_answer(
        &mut self,
        want: Range<u64>,
        content_range: Option<&str>,
        body: Vec<u8>,
    ) -> Result<(), WeightsError> {
        match content_range.and_then(parse_content_range) {
            Some((got, total)) if got == want && total == self.file_len => self.supply(want, body),
            Some((got, total)) => Err(WeightsError::Ranged(format!(
                "asked for bytes {}-{} of {}, the server sent {}-{} of {total}",
                want.start,
                want.end.saturating_sub(1),
                self.file_len,
                got.start,
                got.end - 1
            ))),
            None => Err(WeightsError::Ranged(
                "a partial answer without a usable Content-Range".into(),
            )),
        }
    }

    /// The bytes of one range from [`wanted`](Self::wanted), exactly as long
    /// as the range.
    pub fn supply(&mut self, range: Range<u64>, bytes: Vec<u8>) -> Result<(), WeightsError> {
        let Some(at) = self.wanted.iter().position(|w| *w == range) else {
            return Err(WeightsError::Ranged(format!(
                "bytes {}-{} were not asked for",
                range.start, range.end
            )));
        };
        if bytes.len() as u64 != range.end - range.start {
            return Err(WeightsError::Ranged(format!(
                "range {}-{} answered with {} bytes",
                range.start,
                range.end,
                bytes.len()
            )));
        }
        self.wanted.swap_remove(at);
        self.transferred += bytes.len() as u64;
        self.fetched.insert(range.start, bytes);
        if self.wanted.is_empty() {
            self.advance()?;
        }
        Ok(())
    }

    /// The validated weights, once [`is_complete`](Self::is_complete).
    pub fn finish(mut self) -> Result<Weights, WeightsError> {
        if !self.is_complete() {
            return Err(WeightsError::Ranged(
                "the checkpoint is not completely read yet".into(),
            ));
        }
        let storages = std::mem::take(&mut self.storages);
        let used = self
            .used
            .take()
            .ok_or_else(|| WeightsError::Ranged("the checkpoint's data.pkl was not read".into()))?;
        Weights::validate(checkpoint::tensors(used, |key| {
            storages
                .get(key)
                .map(|b| Source::copied(b.as_slice()))
                .ok_or_else(|| format!("storage {key} was not fetched"))
        })?)
    }

    fn advance(&mut self) -> Result<(), WeightsError> {
        match self.round {
            Round::Directory => self.after_tail(),
            Round::Pickle => self.after_pickle(),
            Round::Storages => self.after_storages(),
            Round::Done => Ok(()),
        }
    }

    fn after_tail(&mut self) -> Result<(), WeightsError> {
        // The new bytes come just before those already held.
        let (start, mut tail) = self.fetched.pop_first().expect("one range fetched");
        tail.append(&mut self.tail);
        self.tail = tail;
        self.tail_start = start;
        match zip::read_tail(&self.tail, self.file_len)? {
            Tail::NeedFrom(from) if from < self.tail_start => {
                self.wanted = std::iter::once(from..self.tail_start).collect();
                Ok(())
            }
            Tail::NeedFrom(_) => Err(zip::ZipError::Corrupt("end records loop back").into()),
            Tail::Directory(directory) => {
                self.tail = Vec::new();
                self.set_directory(directory)
            }
        }
    }

    fn set_directory(&mut self, directory: Directory) -> Result<(), WeightsError> {
        let mut starts: Vec<u64> = directory.entries.iter().map(|e| e.local_header).collect();
        starts.push(directory.start);
        starts.sort_unstable();
        let (pkl, prefix) = find_pickle(directory.entries.iter().map(|e| e.name.as_str()))?;
        for e in directory.entries {
            if e.local_header >= directory.start {
                return Err(zip::ZipError::Corrupt("entry after the central directory").into());
            }
            let next = starts[starts.partition_point(|&s| s <= e.local_header)];
            let span = e.local_header..next;
            self.entries.insert(e.name.clone(), (e, span));
        }
        self.wanted = vec![self.entries[&pkl].1.clone()];
        self.prefix = prefix;
        self.round = Round::Pickle;
        Ok(())
    }

    fn entry(&self, name: &str) -> Result<&(EntryInfo, Range<u64>), WeightsError> {
        self.entries
            .get(name)
            .ok_or_else(|| zip::ZipError::Missing(name.to_string()).into())
    }

    fn after_pickle(&mut self) -> Result<(), WeightsError> {
        let (_, span) = self.fetched.pop_first().expect("one range fetched");
        let (pkl, _) = self.entry(&format!("{}data.pkl", self.prefix))?;
        let used = checkpoint::used_views(&zip::entry_bytes(pkl, &span)?)?;
        let mut keys: Vec<String> = used
            .tensors
            .values()
            .map(|r| r.storage.key.clone())
            .collect();
        keys.sort();
        keys.dedup();
        let mut spans = Vec::new();
        for key in &keys {
            let name = storage_entry(&self.prefix, key);
            let Ok((_, span)) = self.entry(&name) else {
                let tensor = used
                    .tensors
                    .iter()
                    .find(|(_, r)| r.storage.key == *key)
                    .map_or(String::new(), |(n, _)| n.clone());
                return Err(WeightsError::Storage {
                    name: tensor,
                    reason: format!("ZIP entry {name:?} not found"),
                });
            };
            spans.push(span.clone());
        }
        self.state_dict_bytes = spans.iter().map(|s| s.end - s.start).sum();
        self.keys = keys;
        self.used = Some(used);
        spans.sort_by_key(|s| s.start);
        self.wanted = coalesce(&spans);
        self.round = if self.wanted.is_empty() {
            Round::Done
        } else {
            Round::Storages
        };
        Ok(())
    }

    fn after_storages(&mut self) -> Result<(), WeightsError> {
        let fetched = std::mem::take(&mut self.fetched);
        for key in &self.keys {
            let (entry, span) = self.entry(&storage_entry(&self.prefix, key))?;
            // The range holding this span starts at or before it.
            let (&start, bytes) = fetched
                .range(..=span.start)
                .next_back()
                .expect("every span was asked for");
            let lo = (span.start - start) as usize;
            let hi = (span.end - start) as usize;
            let data = zip::entry_bytes(entry, &bytes[lo..hi])?.into_owned();
            self.storages.insert(key.clone(), data);
        }
        self.round = Round::Done;
        Ok(())
    }
}

/// The `Range` header value asking for `range` (half-open), e.g.
/// `bytes=0-99` for `0..100`.
pub fn range_header(range: &Range<u64>) -> String {
    format!("bytes={}-{}", range.start, range.end.saturating_sub(1))
}

/// The `Range` header value of the first request, for a file whose length
/// is not known yet: its last [`FIRST_TAIL_BYTES`] (all of it when shorter).
pub fn first_range_header() -> String {
    format!("bytes=-{FIRST_TAIL_BYTES}")
}

/// Reads a 206 answer's `Content-Range: bytes a-b/total` into the half-open
/// range it carries and the file's length; `None` for anything else
/// (`bytes */total`, an unknown length `*`, or a range past the end).
pub fn parse_content_range(value: &str) -> Option<(Range<u64>, u64)> {
    let rest = value.trim().strip_prefix("bytes")?.trim_start();
    let (span, total) = rest.split_once('/')?;
    let (a, b) = span.split_once('-')?;
    let (a, b): (u64, u64) = (a.trim().parse().ok()?, b.trim().parse().ok()?);
    let total: u64 = total.trim().parse().ok()?;
    (a <= b && b < total).then(|| (a..b + 1, total))
}

/// Merges touching spans (sorted by start) into ranges of at most
/// [`MAX_RANGE_BYTES`], never across a gap: a gap is bytes nobody needs.
fn coalesce(spans: &[Range<u64>]) -> Vec<Range<u64>> {
    let mut out: Vec<Range<u64>> = Vec::new();
    for s in spans {
        match out.last_mut() {
            Some(last) if last.end == s.start && s.end - last.start <= MAX_RANGE_BYTES => {
                last.end = s.end;
            }
            _ => out.push(s.clone()),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn content_ranges_are_read_as_rfc_9110_writes_them() {
        assert_eq!(parse_content_range("bytes 0-99/1000"), Some((0..100, 1000)));
        assert_eq!(
            parse_content_range("bytes 992-999/1000"),
            Some((992..1000, 1000))
        );
        assert_eq!(parse_content_range("bytes */1000"), None);
        assert_eq!(parse_content_range("bytes 0-99/*"), None);
        assert_eq!(parse_content_range("bytes 0-1000/1000"), None);
        assert_eq!(parse_content_range("bytes 9-3/1000"), None);
        assert_eq!(range_header(&(10..20)), "bytes=10-19");
        assert_eq!(first_range_header(), format!("bytes=-{FIRST_TAIL_BYTES}"));
    }

    #[test]
    fn coalesces_touching_spans_only() {
        let spans = [0..10, 10..20, 25..30, 30..31];
        assert_eq!(coalesce(&spans), vec![0..20, 25..31]);
        let big = MAX_RANGE_BYTES - 5;
        let spans = [0..big, big..big + 10];
        assert_eq!(coalesce(&spans).len(), 2);
    }

    #[test]
    fn refuses_ranges_not_asked_for_or_of_the_wrong_length() {
        let mut r = RangedCheckpoint::new(100_000);
        let want = r.wanted()[0].clone();
        assert_eq!(want, 100_000 - FIRST_TAIL_BYTES..100_000);
        assert!(r.supply(0..10, vec![0; 10]).is_err());
        assert!(r.supply(want.clone(), vec![0; 10]).is_err());
        // No end record in the last 8 KiB: a comment could hide it, so
        // the reader asks back to the furthest place it could start; not
        // there either, the bytes are no ZIP archive.
        r.supply(want.clone(), vec![0; FIRST_TAIL_BYTES as usize])
            .unwrap();
        let back = 100_000 - zip::MAX_EOCD_DISTANCE..want.start;
        assert_eq!(r.wanted(), std::slice::from_ref(&back));
        let len = (back.end - back.start) as usize;
        assert!(matches!(
            r.supply(back, vec![0; len]),
            Err(WeightsError::Zip(zip::ZipError::NotZip))
        ));
    }
}
