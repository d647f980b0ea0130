//! The semantic classes of a BEV mask and their single palette.
//!
//! The channel order is MIA's and is part of the on-disk format, so it is fixed
//! here once. Every picture of a mask (CLI previews, the web app, the dataset
//! site) takes its colours from [`BevClass::color`] so a legend means the same
//! thing everywhere.

/// One channel of a BEV semantic mask, in MIA's channel order.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum BevClass {
    /// Carriageways of roads (channel 0).
    Road = 0,
    /// Pedestrian and cycle crossings (channel 1).
    Crossing = 1,
    /// Sidewalks and other explicitly pedestrian ways; MIA calls it
    /// `explicit_pedestrian` (channel 2).
    Sidewalk = 2,
    /// Parks and playgrounds (channel 3, not predicted by Mapper).
    Park = 3,
    /// Buildings (channel 4).
    Building = 4,
    /// Water (channel 5, not predicted by Mapper).
    Water = 5,
    /// Vegetated terrain: grass, woods, pitches (channel 6).
    Terrain = 6,
    /// Parking areas (channel 7).
    Parking = 7,
    /// Railways (channel 8, not predicted by Mapper).
    Train = 8,
}

impl BevClass {
    /// All nine classes in channel order.
    pub const ALL: [BevClass; 9] = [
        BevClass::Road,
        BevClass::Crossing,
        BevClass::Sidewalk,
        BevClass::Park,
        BevClass::Building,
        BevClass::Water,
        BevClass::Terrain,
        BevClass::Parking,
        BevClass::Train,
    ];

    /// The six classes Mapper predicts, in Mapper's output order
    /// (channels 0, 1, 2, 4, 6, 7 of the full mask).
    pub const MAPPER: [BevClass; 6] = [
        BevClass::Road,
        BevClass::Crossing,
        BevClass::Sidewalk,
        BevClass::Building,
        BevClass::Terrain,
        BevClass::Parking,
    ];

    /// Order in which previews paint classes: later entries cover earlier
    /// ones, so small but important classes (crossings, buildings) stay visible.
    pub const PAINT_ORDER: [BevClass; 9] = [
        BevClass::Terrain,
        BevClass::Water,
        BevClass::Park,
        BevClass::Parking,
        BevClass::Train,
        BevClass::Road,
        BevClass::Sidewalk,
        BevClass::Crossing,
        BevClass::Building,
    ];

    /// The channel index of this class in a 9-channel mask.
    pub fn channel(self) -> usize {
        self as usize
    }

    /// The class stored in a channel, if the index is in range.
    pub fn from_channel(channel: usize) -> Option<BevClass> {
        Self::ALL.get(channel).copied()
    }

    /// The name used in style files, JSON reports and legends.
    pub fn name(self) -> &'static str {
        match self {
            BevClass::Road => "road",
            BevClass::Crossing => "crossing",
            BevClass::Sidewalk => "sidewalk",
            BevClass::Park => "park",
            BevClass::Building => "building",
            BevClass::Water => "water",
            BevClass::Terrain => "terrain",
            BevClass::Parking => "parking",
            BevClass::Train => "train",
        }
    }

    /// Parses a class name as written by [`BevClass::name`].
    pub fn from_name(name: &str) -> Option<BevClass> {
        Self::ALL.into_iter().find(|c| c.name() == name)
    }

    /// The colour (sRGB) this class is drawn with in every mask picture.
    pub fn color(self) -> [u8; 3] {
        match self {
            BevClass::Road => [68, 68, 76],
            BevClass::Crossing => [240, 120, 30],
            BevClass::Sidewalk => [238, 206, 92],
            BevClass::Park => [150, 210, 120],
            BevClass::Building => [196, 70, 150],
            BevClass::Water => [70, 130, 210],
            BevClass::Terrain => [86, 158, 62],
            BevClass::Parking => [140, 150, 215],
            BevClass::Train => [130, 86, 60],
        }
    }

    /// The colour as a `#rrggbb` string, for SVG and CSS.
    pub fn hex(self) -> String {
        let [r, g, b] = self.color();
        format!("#{r:02x}{g:02x}{b:02x}")
    }
}

impl std::fmt::Display for BevClass {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mapper_classes_are_mias_channels_0_1_2_4_6_7() {
        let channels: Vec<usize> = BevClass::MAPPER.iter().map(|c| c.channel()).collect();
        assert_eq!(channels, vec![0, 1, 2, 4, 6, 7]);
    }

    #[test]
    fn names_round_trip_and_paint_order_covers_all() {
        for c in BevClass::ALL {
            assert_eq!(BevClass::from_name(c.name()), Some(c));
            assert!(BevClass::PAINT_ORDER.contains(&c));
        }
        assert_eq!(BevClass::from_name("explicit_pedestrian"), None);
    }
}
