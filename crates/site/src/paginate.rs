//! Splitting a gallery into pages, and a page navigation whose size does not
//! grow with the number of pages.
//!
//! A million pairs at 48 a page is 20,834 pages; listing them all on every
//! page would itself cost about a megabyte, so each page links to the
//! first, the last, and a few around itself.

use std::ops::Range;

/// The default number of samples on a gallery page: with thumbnails of
/// about 20 KB and mask pictures of about 5 KB, a page and its pictures stay
/// near 1 MB.
pub const DEFAULT_PER_PAGE: usize = 48;

/// How many pages on each side of the current one the navigation lists.
pub const NAV_RADIUS: usize = 3;

/// `total` items cut into pages of `per_page`. Pages are numbered from 1.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Pagination {
    /// Number of items.
    pub total: usize,
    /// Items per page (at least 1).
    pub per_page: usize,
}

/// One entry of a page navigation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NavItem {
    /// A link to (or, for the current page, the label of) page `n`.
    Page(usize),
    /// Pages left out between two listed ones.
    Gap,
}

impl Pagination {
    /// Pages of `per_page` items (a `per_page` of 0 is taken as 1).
    pub fn new(total: usize, per_page: usize) -> Pagination {
        Pagination {
            total,
            per_page: per_page.max(1),
        }
    }

    /// Number of pages; an empty gallery still has one (empty) page, so
    /// every gallery link has a target.
    pub fn pages(&self) -> usize {
        self.total.div_ceil(self.per_page).max(1)
    }

    /// The items on page `page` (1-based); empty past the last page.
    pub fn range(&self, page: usize) -> Range<usize> {
        let start = page.saturating_sub(1).saturating_mul(self.per_page);
        let start = start.min(self.total);
        start..start.saturating_add(self.per_page).min(self.total)
    }

    /// The page (1-based) that item `index` is on.
    pub fn page_of(&self, index: usize) -> usize {
        index / self.per_page + 1
    }

    /// The navigation for page `current`: page 1, the pages within
    /// [`NAV_RADIUS`] of `current`, the last page, and gaps between them.
    /// At most `2·NAV_RADIUS + 5` entries, whatever the number of pages.
    pub fn nav(&self, current: usize) -> Vec<NavItem> {
        let last = self.pages();
        let current = current.clamp(1, last);
        let lo = current.saturating_sub(NAV_RADIUS).max(1);
        let hi = (current + NAV_RADIUS).min(last);
        let mut out = Vec::new();
        if lo > 1 {
            out.push(NavItem::Page(1));
            if lo > 2 {
                out.push(NavItem::Gap);
            }
        }
        out.extend((lo..=hi).map(NavItem::Page));
        if hi < last {
            if hi + 1 < last {
                out.push(NavItem::Gap);
            }
            out.push(NavItem::Page(last));
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn page_counts_and_ranges() {
        let p = Pagination::new(100, 48);
        assert_eq!(p.pages(), 3);
        assert_eq!(p.range(1), 0..48);
        assert_eq!(p.range(2), 48..96);
        assert_eq!(p.range(3), 96..100);
        assert_eq!(p.range(4), 100..100);
        assert_eq!(p.range(0), 0..48);
        assert_eq!(p.page_of(0), 1);
        assert_eq!(p.page_of(47), 1);
        assert_eq!(p.page_of(48), 2);
        assert_eq!(p.page_of(99), 3);
        assert_eq!(Pagination::new(96, 48).pages(), 2);
        assert_eq!(Pagination::new(0, 48).pages(), 1);
        assert_eq!(Pagination::new(0, 48).range(1), 0..0);
        assert_eq!(Pagination::new(5, 0).pages(), 5);
    }

    #[test]
    fn ranges_partition_the_items() {
        for (total, per) in [(1, 1), (47, 48), (48, 48), (49, 48), (1000, 7)] {
            let p = Pagination::new(total, per);
            let mut next = 0;
            for page in 1..=p.pages() {
                let r = p.range(page);
                assert_eq!(r.start, next);
                assert!(!r.is_empty() && r.len() <= per);
                for i in r.clone() {
                    assert_eq!(p.page_of(i), page);
                }
                next = r.end;
            }
            assert_eq!(next, total);
        }
    }

    #[test]
    fn navigation_is_windowed() {
        use NavItem::{Gap, Page};
        let p = Pagination::new(1_000_000, 48);
        assert_eq!(p.pages(), 20_834);
        assert_eq!(
            p.nav(1),
            vec![Page(1), Page(2), Page(3), Page(4), Gap, Page(20_834)]
        );
        assert_eq!(
            p.nav(10_000),
            vec![
                Page(1),
                Gap,
                Page(9_997),
                Page(9_998),
                Page(9_999),
                Page(10_000),
                Page(10_001),
                Page(10_002),
                Page(10_003),
                Gap,
                Page(20_834)
            ]
        );
        assert_eq!(
            p.nav(20_834),
            vec![
                Page(1),
                Gap,
                Page(20_831),
                Page(20_832),
                Page(20_833),
                Page(20_834)
            ]
        );
        // No gap where nothing is left out.
        assert_eq!(
            Pagination::new(48 * 5, 48).nav(1),
            vec![Page(1), Page(2), Page(3), Page(4), Page(5)]
        );
        assert_eq!(
            Pagination::new(48 * 6, 48).nav(1),
            vec![Page(1), Page(2), Page(3), Page(4), Gap, Page(6)]
        );
        assert_eq!(
            Pagination::new(48 * 8, 48).nav(5),
            (1..=8).map(Page).collect::<Vec<_>>()
        );
        assert_eq!(Pagination::new(0, 48).nav(1), vec![Page(1)]);
        for cur in [1, 2, 5, 100, 20_000, 20_834] {
            assert!(p.nav(cur).len() <= 2 * NAV_RADIUS + 5);
        }
    }
}
