//! Geometric queries on rod backbones, one query per file.

mod closest_points_segment_segment;

pub use closest_points_segment_segment::{closest_points_segment_segment, ClosestPoints};
