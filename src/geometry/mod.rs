//! Pure geometry: convex polyhedra with face topology, hulls, and exact distance queries.
//! No I/O, no async, no ROS types.

pub mod polyhedron;

pub use polyhedron::{BodyKind, ConvexPolyhedron, FaceId, Feature, Plane, TopologyError, VertexId};
