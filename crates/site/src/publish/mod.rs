//! Publishing a site into a directory, and what makes a rerun safe and
//! cheap: the policy of `mapit site`, beside the pages it writes, with the
//! file system given by the caller ([`Disk`]) so this crate does no file
//! I/O of its own.
//!
//! A run, in order:
//!
//! 1. [`Output::claim`] takes the output directory: a new or empty one, or
//!    one with the [`MARKER`] an earlier run left; any other is refused
//!    untouched. [`Output::load_state`] reads what the last run made
//!    ([`SiteState`]).
//! 2. Place by place, so memory holds one place's samples: a place whose
//!    inputs' [`Fingerprint`] is the one recorded is kept whole
//!    ([`Output::keep_place`]); any other gets its pictures
//!    ([`Output::pictures_of`], per sample, in any order or in parallel:
//!    those missing or older than their sources are made, and a sample
//!    whose files do not read is left out, with nothing new written), then
//!    its [`PlacePlan`] of the samples kept, every page rendered job by job
//!    and written with [`Output::put`], which leaves files whose bytes have
//!    not changed alone; [`Output::finish_place`] sweeps its folders and
//!    [`Output::save_state`] records it.
//! 3. The site-wide files ([`SitePages`]) from every place's
//!    [`PlaceIndex`], and [`Output::copy_app`], the same way.
//! 4. [`Output::remove_stale`]: whatever an earlier run left in the
//!    [`OWNED_DIRS`] that this one did not produce or keep goes (places no
//!    longer in the dataset with it), so the directory ends as a fresh run
//!    would leave it.
//!
//! Modules, each using only those after it: `app` (what a run copies),
//! `state` (what it records), `pictures` (what it makes), `output`
//! (incremental writes and the sweep), `claim` (the marker and the owned
//! folders), `site_pages` (the site-wide files), `place` (one place's
//! files), `site_file`, `error`, `disk`.

mod app;
mod claim;
mod disk;
mod error;
mod output;
mod pictures;
mod place;
mod site_file;
mod site_pages;
mod state;

pub use claim::{MARKER, OWNED_DIRS};
pub use disk::{Disk, Entry, Stamp};
pub use error::PublishError;
pub use output::Output;
pub use pictures::{Masks, PictureSet, SampleSources};
pub use place::{PlaceIndex, PlacePlan, PlanSample};
pub use site_file::SiteFile;
pub use site_pages::SitePages;
pub use state::{Fingerprint, PlaceRecord, SiteState, STATE_FILE};

#[cfg(test)]
mod mem_disk;
