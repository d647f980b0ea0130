//! The file and folder names of a MIA dataset, and [`Place`], which joins
//! them to a place's folder.
//!
//! Joining paths is not I/O: nothing here touches the disk. Callers check
//! which files exist.

use std::path::{Path, PathBuf};

/// The photos of a place: `images/<view>.jpg`.
pub const IMAGES_DIR: &str = "images";
/// `dump.json`: poses and cameras, per sequence.
pub const DUMP_FILE: &str = "dump.json";
/// The place's query and bounding box, as MIA's FPV stage writes it.
pub const BOUNDARY_FILE: &str = "boundary_info.json";
/// One place's part of the split file (written by `mapit curate`).
pub const PLACE_SPLIT_FILE: &str = "split.json";
/// The split file for every place, at the dataset's root: the file to give
/// MIA's trainer as `data.split`.
pub const SPLIT_FILE: &str = "splits.json";
/// A view's name is its image id followed by this.
pub const VIEW_SUFFIX: &str = "_undistorted";
/// The photo's file extension.
pub const IMAGE_EXTENSION: &str = "jpg";

/// Files `mapit curate` adds to a place: the reports `mapit stats` reads
/// back, and the folders the engine keeps its work in.
pub mod curate {
    /// What each of MIA's filters kept.
    pub const FILTER_REPORT_FILE: &str = "filter_report.json";
    /// The keyframes chosen per sequence.
    pub const KEYFRAMES_FILE: &str = "keyframes.json";
    /// Images (or tiles) dropped by an error, one JSON object a line.
    pub const FAILED_FILE: &str = "failed.jsonl";
    /// Curation yields, stage by stage, when a tool wrote them.
    pub const YIELDS_FILE: &str = "yields.json";
    /// The OSM data of the place's z14 tiles, one file per tile or piece
    /// of one (`osm_cache/<z>_<x>_<y>.osm`).
    pub const OSM_CACHE_DIR: &str = "osm_cache";
    /// The engine's checkpoints (`cache/…`).
    pub const CACHE_DIR: &str = "cache";
    /// Under [`CACHE_DIR`]: the pose record of each downloaded photo
    /// (`cache/views/<id>.json`), what `dump.json` is put together from.
    pub const VIEW_RECORDS_DIR: &str = "views";

    /// A view record's file name: `<id>.json`.
    pub fn view_record_file(id: &str) -> String {
        format!("{id}.json")
    }

    /// The image id of a view record's file name, if it is one.
    pub fn id_of_view_record_file(name: &str) -> Option<&str> {
        name.strip_suffix(".json")
    }
}

/// The folders of a place that hold one file per image or tile (photos,
/// masks, OSM): the bulk of a dataset, which a reader of its small files
/// can leave where it is.
pub const BULK_DIRS: [&str; 4] = [
    IMAGES_DIR,
    MaskKind::Semantic.dir(),
    MaskKind::Visibility.dir(),
    curate::OSM_CACHE_DIR,
];

/// The view name of image `id`: `<id>_undistorted`.
pub fn view_name(id: &str) -> String {
    format!("{id}{VIEW_SUFFIX}")
}

/// The image id of a view: its name up to the first `_`, as MIA's data
/// module takes it.
pub fn id_of_view(view: &str) -> &str {
    view.split('_').next().unwrap_or(view)
}

/// The photo's file name for a view: `<view>.jpg`.
pub fn image_file(view: &str) -> String {
    format!("{view}.{IMAGE_EXTENSION}")
}

/// The image id of a photo's file name (`<id>_undistorted.jpg`), if it is
/// one.
pub fn id_of_image_file(name: &str) -> Option<&str> {
    name.strip_suffix(IMAGE_EXTENSION)?
        .strip_suffix('.')?
        .strip_suffix(VIEW_SUFFIX)
}

/// The two masks of a sample.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum MaskKind {
    /// `semantic_masks/`: bool (224, 224, 9).
    Semantic,
    /// `flood_fill/`: uint8 (224, 224), the visibility mask.
    Visibility,
}

impl MaskKind {
    /// Both kinds.
    pub const ALL: [MaskKind; 2] = [MaskKind::Semantic, MaskKind::Visibility];

    /// The folder, relative to the place.
    pub const fn dir(self) -> &'static str {
        match self {
            MaskKind::Semantic => "semantic_masks",
            MaskKind::Visibility => "flood_fill",
        }
    }
}

/// How a mask file is stored.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum MaskFormat {
    /// A NumPy `.npy` file (released datasets, and what mapit writes).
    Npy,
    /// A `.npz` archive from `np.savez_compressed` (MIA's BEV stage).
    Npz,
}

impl MaskFormat {
    /// The formats in the order a reader looks for them.
    pub const ALL: [MaskFormat; 2] = [MaskFormat::Npy, MaskFormat::Npz];

    /// The file extension, without the dot.
    pub const fn extension(self) -> &'static str {
        match self {
            MaskFormat::Npy => "npy",
            MaskFormat::Npz => "npz",
        }
    }
}

impl std::fmt::Display for MaskFormat {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, ".{}", self.extension())
    }
}

/// A mask's file name: `<id>.npy` or `<id>.npz`.
pub fn mask_file(id: &str, format: MaskFormat) -> String {
    format!("{id}.{}", format.extension())
}

/// The image id and format of a mask's file name, if it is one.
pub fn parse_mask_file(name: &str) -> Option<(&str, MaskFormat)> {
    MaskFormat::ALL.into_iter().find_map(|f| {
        let id = name.strip_suffix(f.extension())?.strip_suffix('.')?;
        (!id.is_empty()).then_some((id, f))
    })
}

/// MIA's Parquet tables, in the order its FPV stage writes them.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum TableFile {
    /// Every image of the place's tiles.
    ImagePoints,
    /// Graph API metadata of those images.
    ImageMetadata,
    /// The images MIA's filters keep.
    ImageMetadataFiltered,
    /// The images that made it into `dump.json` (the keyframes with a photo).
    ImageMetadataFilteredProcessed,
}

impl TableFile {
    /// The file name, relative to the place.
    pub const fn file_name(self) -> &'static str {
        match self {
            TableFile::ImagePoints => "image_points.parquet",
            TableFile::ImageMetadata => "image_metadata.parquet",
            TableFile::ImageMetadataFiltered => "image_metadata_filtered.parquet",
            TableFile::ImageMetadataFilteredProcessed => {
                "image_metadata_filtered_processed.parquet"
            }
        }
    }
}

/// A place's folder, and where each of its files is.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Place {
    root: PathBuf,
}

impl Place {
    /// The place whose folder is `root`.
    pub fn new(root: impl Into<PathBuf>) -> Place {
        Place { root: root.into() }
    }

    /// The folder.
    pub fn root(&self) -> &Path {
        &self.root
    }

    /// The folder's name: the place (MIA's scene) in the split file.
    pub fn name(&self) -> String {
        self.root
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default()
    }

    /// `dump.json`.
    pub fn dump(&self) -> PathBuf {
        self.root.join(DUMP_FILE)
    }

    /// `images/`.
    pub fn images_dir(&self) -> PathBuf {
        self.root.join(IMAGES_DIR)
    }

    /// The photo of a view: `images/<view>.jpg`.
    pub fn image(&self, view: &str) -> PathBuf {
        self.images_dir().join(image_file(view))
    }

    /// The photo of image `id`: `images/<id>_undistorted.jpg`.
    pub fn image_of_id(&self, id: &str) -> PathBuf {
        self.image(&view_name(id))
    }

    /// A mask folder.
    pub fn mask_dir(&self, kind: MaskKind) -> PathBuf {
        self.root.join(kind.dir())
    }

    /// A mask file of image `id` in `format`.
    pub fn mask(&self, kind: MaskKind, id: &str, format: MaskFormat) -> PathBuf {
        self.mask_dir(kind).join(mask_file(id, format))
    }

    /// A Parquet table.
    pub fn table(&self, table: TableFile) -> PathBuf {
        self.root.join(table.file_name())
    }

    /// `boundary_info.json`.
    pub fn boundary(&self) -> PathBuf {
        self.root.join(BOUNDARY_FILE)
    }

    /// This place's `split.json`.
    pub fn split(&self) -> PathBuf {
        self.root.join(PLACE_SPLIT_FILE)
    }

    /// `osm_cache/`.
    pub fn osm_cache_dir(&self) -> PathBuf {
        self.root.join(curate::OSM_CACHE_DIR)
    }

    /// A folder of the engine's checkpoints: `cache/<sub>`.
    pub fn cache(&self, sub: &str) -> PathBuf {
        self.root.join(curate::CACHE_DIR).join(sub)
    }

    /// `cache/views/`.
    pub fn view_records_dir(&self) -> PathBuf {
        self.cache(curate::VIEW_RECORDS_DIR)
    }

    /// The pose record of image `id`: `cache/views/<id>.json`.
    pub fn view_record(&self, id: &str) -> PathBuf {
        self.view_records_dir().join(curate::view_record_file(id))
    }

    /// Any other file of the place, such as [`curate::KEYFRAMES_FILE`].
    pub fn file(&self, name: &str) -> PathBuf {
        self.root.join(name)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_odd_names_are_refused() {
        assert_eq!(view_name("123"), "123_undistorted");
        assert_eq!(id_of_view("123_undistorted"), "123");
        assert_eq!(id_of_view("123_front_undistorted"), "123");
        assert_eq!(id_of_image_file("123_undistorted.jpg"), Some("123"));
        assert_eq!(id_of_image_file("123.jpg"), None);
        assert_eq!(id_of_image_file("123_undistortedjpg"), None);
        assert_eq!(parse_mask_file("9.npz"), Some(("9", MaskFormat::Npz)));
        assert_eq!(parse_mask_file("9.npy"), Some(("9", MaskFormat::Npy)));
        assert_eq!(parse_mask_file(".npy"), None);
        assert_eq!(parse_mask_file("9npy"), None);
        assert_eq!(parse_mask_file("9.png"), None);
        let p = Place::new("/d/lund");
        assert_eq!(p.name(), "lund");
        assert_eq!(
            p.mask(MaskKind::Visibility, "7", MaskFormat::Npz),
            Path::new("/d/lund/flood_fill/7.npz")
        );
        assert_eq!(
            p.image_of_id("7"),
            Path::new("/d/lund/images/7_undistorted.jpg")
        );
    }

    #[test]
    fn the_engines_folders_are_named_here_too() {
        let p = Place::new("/d/lund");
        assert_eq!(p.view_record("7"), Path::new("/d/lund/cache/views/7.json"));
        assert_eq!(curate::id_of_view_record_file("7.json"), Some("7"));
        assert_eq!(p.osm_cache_dir(), Path::new("/d/lund/osm_cache"));
        assert_eq!(
            BULK_DIRS,
            ["images", "semantic_masks", "flood_fill", "osm_cache"]
        );
    }
}
