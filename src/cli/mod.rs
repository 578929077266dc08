//! The `link_distance` subcommands other than `node`: one file each, each the command-line face
//! of a library part (the query front end of [`crate::geometry`], the hull report and export of
//! [`crate::scene`], the bag replay of [`crate::replay`], and the demo that runs the node of
//! [`crate::ros`] against a bag). They sit here, above those modules, so that none of them has
//! to reach into another for its command.

pub mod demo;
pub mod export;
pub mod hull;
pub mod init;
pub mod query;
pub mod replay;
