//! The mesh files read during one scene build, each read once: links built in parallel that
//! share a mesh file wait for its first reader instead of reading it again.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, PoisonError};

use super::mesh::{self, MeshError, MeshLimits, MeshPoints};

/// One file's slot: empty until a reader has read the file. A reader that failed (or panicked)
/// leaves it empty, so the next reader reports the file's error itself.
type Slot = Arc<Mutex<Option<Arc<MeshPoints>>>>;

/// Shared cache of mesh files read during one build (a file used by several links is read once).
#[derive(Default)]
pub struct MeshCache {
    files: Mutex<HashMap<PathBuf, Slot>>,
}

impl MeshCache {
    /// The points of the mesh file at `path`, and whether this call read it. The map is locked
    /// only to find the file's slot; the slot stays locked while the file is read, so a second
    /// reader of the same file waits for the first and reads nothing, while readers of other
    /// files go on.
    pub(super) fn get(&self, path: &Path, limits: &MeshLimits) -> Result<(Arc<MeshPoints>, bool), MeshError> {
        let slot = self.files.lock().unwrap().entry(path.to_path_buf()).or_default().clone();
        let mut points = slot.lock().unwrap_or_else(PoisonError::into_inner);
        if let Some(m) = points.as_ref() {
            return Ok((m.clone(), false));
        }
        let m = Arc::new(mesh::load_mesh_points(path, limits)?);
        *points = Some(m.clone());
        Ok((m, true))
    }

    /// Mesh files read and their bytes.
    pub(super) fn totals(&self) -> (usize, u64) {
        let files = self.files.lock().unwrap();
        let read: Vec<Arc<MeshPoints>> =
            files.values().filter_map(|s| s.lock().unwrap_or_else(PoisonError::into_inner).clone()).collect();
        (read.len(), read.iter().map(|m| m.file_bytes).sum())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicUsize, Ordering};
    use std::sync::Barrier;

    /// Eight builders reaching the same mesh file at once: one reads it, the others get its
    /// points (before, each that found the file missing from the map read it too).
    #[test]
    fn parallel_readers_of_one_file_read_it_once() {
        let dir = std::env::temp_dir().join(format!("ldm_mesh_cache_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("tetra.obj");
        let obj = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\nf 1 2 4\nf 1 3 4\nf 2 3 4\n";
        std::fs::write(&path, obj).unwrap();
        let cache = MeshCache::default();
        let (start, reads) = (Barrier::new(8), AtomicUsize::new(0));
        std::thread::scope(|s| {
            for _ in 0..8 {
                s.spawn(|| {
                    start.wait();
                    let (m, read) = cache.get(&path, &MeshLimits::default()).unwrap();
                    assert_eq!(m.points.len(), 4);
                    if read {
                        reads.fetch_add(1, Ordering::Relaxed);
                    }
                });
            }
        });
        assert_eq!(reads.into_inner(), 1);
        assert_eq!(cache.totals(), (1, obj.len() as u64));
        // A file that cannot be read is not cached: each reader gets its error.
        let missing = dir.join("missing.obj");
        assert!(cache.get(&missing, &MeshLimits::default()).is_err());
        assert!(cache.get(&missing, &MeshLimits::default()).is_err());
        assert_eq!(cache.totals(), (1, obj.len() as u64));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
