#![doc = include_str!("../README.md")]
//! link_distance_monitor: exact minimum distances between convex bodies (robot link hulls and
//! obstacles) with QLDPA, the quasilocal descent-projection algorithm.
//!
//! The [`geometry`] module is the pure core: no I/O, no async, no ROS types. The [`scene`] module
//! reads robot descriptions (URDF, meshes, the pairs config) into link hulls, pairs and kinematics.

pub mod bag;
pub mod cli;
pub mod geometry;
pub mod input_file;
pub mod limits;
pub mod msgs;
pub mod pipeline;
pub mod replay;
pub mod ros;
pub mod scene;
pub mod survey;
mod yaml;
