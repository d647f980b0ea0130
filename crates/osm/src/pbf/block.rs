//! What a primitive block's elements are read against: its string table
//! and its coordinate scaling, with the checks that make an index or a
//! coordinate an error rather than a wrong value.

use crate::error::Result;
use crate::model::{LatLon, MemberType};
use crate::tags::Tags;

use super::context::Ctx;

/// Per-block decoding state: string table and coordinate scaling.
pub(super) struct Block<'a> {
    /// The string table; `None` for a string that is not UTF-8.
    pub(super) strings: Vec<Option<&'a str>>,
    /// Nanodegrees per coordinate unit.
    pub(super) granularity: i64,
    /// Nanodegrees added to every latitude.
    pub(super) lat_offset: i64,
    /// Nanodegrees added to every longitude.
    pub(super) lon_offset: i64,
}

impl Block<'_> {
    /// String `idx` of the table, for element `el`.
    pub(super) fn string(&self, ctx: &Ctx, el: (MemberType, i64), idx: u64) -> Result<&str> {
        match usize::try_from(idx).ok().and_then(|i| self.strings.get(i)) {
            Some(Some(s)) => Ok(s),
            Some(None) => Err(ctx.invalid(Some(el), format!("string #{idx} is not UTF-8"))),
            None => Err(ctx.invalid(
                Some(el),
                format!(
                    "string index {idx} outside the table of {}",
                    self.strings.len()
                ),
            )),
        }
    }

    /// The position of scaled coordinates `lat`, `lon`.
    pub(super) fn coord(
        &self,
        ctx: &Ctx,
        el: (MemberType, i64),
        lat: i64,
        lon: i64,
    ) -> Result<LatLon> {
        let scale = |off: i64, v: i64| {
            self.granularity
                .checked_mul(v)
                .and_then(|x| x.checked_add(off))
                .map(|n| n as f64 / 1e9)
        };
        match (scale(self.lat_offset, lat), scale(self.lon_offset, lon)) {
            (Some(a), Some(o)) if LatLon::new(a, o).is_valid() => Ok(LatLon::new(a, o)),
            _ => Err(ctx.invalid(Some(el), "coordinates out of range")),
        }
    }

    /// Tags from parallel key and value index lists.
    pub(super) fn tags(
        &self,
        ctx: &Ctx,
        el: (MemberType, i64),
        keys: &[u64],
        vals: &[u64],
    ) -> Result<Tags> {
        if keys.len() != vals.len() {
            return Err(ctx.invalid(
                Some(el),
                format!("{} tag keys but {} values", keys.len(), vals.len()),
            ));
        }
        self.tags_from_pairs(ctx, el, keys.iter().copied().zip(vals.iter().copied()))
    }

    /// Tags from string-table index pairs, allocated at their exact size.
    pub(super) fn tags_from_pairs(
        &self,
        ctx: &Ctx,
        el: (MemberType, i64),
        pairs: impl Iterator<Item = (u64, u64)> + Clone,
    ) -> Result<Tags> {
        let mut n = 0;
        let mut bytes = 0;
        for (k, v) in pairs.clone() {
            n += 1;
            bytes += self.string(ctx, el, k)?.len() + self.string(ctx, el, v)?.len();
        }
        if n == 0 {
            return Ok(Tags::new());
        }
        let mut tags = Tags::with_capacity(n, bytes);
        for (k, v) in pairs {
            tags.set(self.string(ctx, el, k)?, self.string(ctx, el, v)?);
        }
        Ok(tags)
    }
}
