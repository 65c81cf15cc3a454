//! Geometric queries on rod backbones, one query per file.

mod closest_points_segment_segment;
mod near_parallel_distance;

pub use closest_points_segment_segment::{
    closest_parameters, closest_points_segment_segment, finish_closest_points, ClosestPoints, CROSSING_TOLERANCE, PARALLEL_TOLERANCE,
};
pub use near_parallel_distance::{
    near_parallel_distance, DistanceGradient, SmoothDistance, END_SMOOTHING, REGULARISATION, SIN2_FULL, SIN2_NONE,
};
