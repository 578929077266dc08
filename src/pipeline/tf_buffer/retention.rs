//! Which frames the buffer holds: the frames the scene looks up and their ancestors first, the
//! others ("spare") up to [`MAX_SPARE_TF_FRAMES`], all up to [`MAX_TF_FRAMES`]. Marking a frame
//! needed stops at the first frame already marked, so building a tree stays linear.

use std::collections::{HashMap, HashSet};

use crate::msgs::TFMessage;

use super::transform::frame_ids;
use super::{Edge, TfBuffer, TfRejected, MAX_SPARE_TF_FRAMES, MAX_TF_FRAMES};

impl TfBuffer {
    /// The frames that `msg`'s own transforms make ancestors of needed frames (linear in the
    /// message: each frame is visited once).
    pub(super) fn ancestors_in_message(&self, msg: &TFMessage) -> HashSet<String> {
        let mut found = HashSet::new();
        if self.scene_frames.is_none() {
            return found;
        }
        let parent_of: HashMap<&str, &str> =
            msg.transforms.iter().filter_map(|t| frame_ids(t).ok()).map(|(p, c)| (c, p)).collect();
        for (&child, &parent) in &parent_of {
            if !self.needed.contains(child) {
                continue;
            }
            let mut at = parent;
            for _ in 0..=parent_of.len() {
                self.step();
                if self.needed.contains(at) || !found.insert(at.to_string()) {
                    break;
                }
                match parent_of.get(at) {
                    Some(&p) => at = p,
                    None => break,
                }
            }
        }
        found
    }

    /// Whether the scene needs `frame` (every frame when no scene was given).
    fn is_needed(&self, frame: &str) -> bool {
        self.scene_frames.is_none() || self.needed.contains(frame) || self.needed_in_message.contains(frame)
    }

    /// Stores a checked transform, making room or refusing it when the buffer is full.
    pub(super) fn store(&mut self, child: &str, edge: Edge) -> Result<(), TfRejected> {
        let needed = self.is_needed(child);
        let refuse_full = |limit: usize, needed: bool| {
            let (parent, child) = (edge.parent.clone(), child.to_string());
            if needed {
                TfRejected::BufferFull { parent, child, limit }
            } else {
                TfRejected::NotNeeded { parent, child, limit }
            }
        };
        let old = self.edges.get(child).map(|e| (e.parent.clone(), e.is_static));
        if old.is_none() {
            if self.edges.len() >= MAX_TF_FRAMES {
                return Err(refuse_full(MAX_TF_FRAMES, true));
            }
            if !needed && self.spare_frame_count() >= MAX_SPARE_TF_FRAMES {
                // A static transform is latched once: it displaces a /tf one, which comes back.
                let victim = if edge.is_static { self.spare_dynamic.iter().next().cloned() } else { None };
                match victim {
                    Some(v) => {
                        self.remove(&v);
                        self.evicted += 1;
                    }
                    None => return Err(refuse_full(MAX_SPARE_TF_FRAMES, false)),
                }
            }
        }
        let reparented = old.as_ref().is_some_and(|(p, _)| *p != edge.parent);
        if let Some((old_parent, _)) = &old {
            if reparented {
                self.release_parent(old_parent);
            }
        }
        if old.is_none() || reparented {
            *self.children.entry(edge.parent.clone()).or_insert(0) += 1;
        }
        let parent = edge.parent.clone();
        let is_static = edge.is_static;
        self.edges.insert(child.to_string(), edge);
        if self.scene_frames.is_some() {
            if needed {
                if reparented {
                    // Old ancestors may no longer be needed: recomputed once the message is in.
                    self.needed_stale = true;
                }
                // The child may be needed by this message only: from now on for good.
                self.needed.insert(child.to_string());
                self.spare_dynamic.remove(child);
                self.spare_static.remove(child);
                self.mark_needed(&parent);
            } else {
                self.spare_dynamic.remove(child);
                self.spare_static.remove(child);
                if is_static {
                    self.spare_static.insert(child.to_string())
                } else {
                    self.spare_dynamic.insert(child.to_string())
                };
            }
        }
        Ok(())
    }

    fn release_parent(&mut self, parent: &str) {
        if let Some(n) = self.children.get_mut(parent) {
            *n -= 1;
            if *n == 0 {
                self.children.remove(parent);
            }
        }
    }

    pub(super) fn remove(&mut self, child: &str) {
        if let Some(e) = self.edges.remove(child) {
            self.release_parent(&e.parent);
        }
        self.spare_dynamic.remove(child);
        self.spare_static.remove(child);
    }

    /// Marks `frame` and its ancestors needed, up to the first frame already marked (whose
    /// ancestors are marked already): each frame is marked once, so building a tree is linear.
    fn mark_needed(&mut self, frame: &str) {
        let mut at = frame.to_string();
        for _ in 0..=self.edges.len() {
            self.step();
            if !self.needed.insert(at.clone()) {
                break;
            }
            self.spare_dynamic.remove(&at);
            self.spare_static.remove(&at);
            match self.edges.get(&at) {
                Some(e) => at = e.parent.clone(),
                None => break,
            }
        }
    }

    /// After a needed frame was re-parented: the needed set from the scene frames again, and
    /// the frames no longer needed become spare (dropped beyond [`MAX_SPARE_TF_FRAMES`], /tf
    /// ones first). Returns the frames dropped.
    pub(super) fn refresh_needed(&mut self) -> usize {
        if !std::mem::take(&mut self.needed_stale) {
            return 0;
        }
        let Some(scene) = self.scene_frames.clone() else { return 0 };
        self.needed = HashSet::new();
        self.spare_dynamic.clear();
        self.spare_static.clear();
        for f in &scene {
            self.mark_needed(f);
        }
        for (child, e) in &self.edges {
            if !self.needed.contains(child) {
                if e.is_static {
                    self.spare_static.insert(child.clone())
                } else {
                    self.spare_dynamic.insert(child.clone())
                };
            }
        }
        let mut dropped = 0;
        while self.spare_frame_count() > MAX_SPARE_TF_FRAMES {
            let victim = self.spare_dynamic.iter().next().or_else(|| self.spare_static.iter().next()).cloned();
            let Some(v) = victim else { break };
            self.remove(&v);
            dropped += 1;
        }
        self.evicted += dropped as u64;
        dropped
    }
}
