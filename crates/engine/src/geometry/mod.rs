//! Geometric queries on rod backbones, one query per file.

mod closest_points_segment_segment;
mod near_parallel_ends;

pub use closest_points_segment_segment::{closest_points_segment_segment, ClosestPoints, PARALLEL_TOLERANCE};
pub use near_parallel_ends::{near_parallel_ends, OverlapEnd, NEAR_PARALLEL_SIN2};
