//! Monitored pairs from the config: explicit pairs, link groups (all pairs, minus adjacent links,
//! minus the SRDF's `disable_collisions`, minus `exclude`), and obstacles against links. Every
//! link name is checked against the URDF.

use std::collections::{HashMap, HashSet};

use super::config::{ConfigError, DistanceThresholds, LinkSet, SceneConfig};
use super::srdf::DisabledPair;
use super::urdf::RobotModel;

/// Why a pair is monitored.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PairOrigin {
    /// Listed in `pairs`.
    Explicit,
    /// From the group with this name (or `group N`).
    Group(String),
    /// An obstacle's `against` list.
    Obstacle,
}

/// One side of a named pair.
#[derive(Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum NamedBody {
    Link(String),
    Obstacle(String),
}

impl std::fmt::Display for NamedBody {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            NamedBody::Link(n) => write!(f, "link {n:?}"),
            NamedBody::Obstacle(n) => write!(f, "obstacle {n:?}"),
        }
    }
}

/// How a group's pairs were chosen.
#[derive(Clone, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct GroupReport {
    pub name: String,
    pub links: usize,
    /// All pairs of the group's links.
    pub candidates: usize,
    pub removed_adjacent: usize,
    pub removed_srdf: usize,
    pub removed_excluded: usize,
    /// Already monitored (explicit or an earlier group).
    pub duplicates: usize,
    pub kept: usize,
}

/// How the pair list was made.
#[derive(Clone, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct PairsReport {
    pub explicit: usize,
    pub groups: Vec<GroupReport>,
    pub obstacle_pairs: usize,
    /// SRDF entries naming links the URDF does not have (ignored).
    pub srdf_unknown: Vec<String>,
    /// Obstacles with no link to be monitored against (not loaded).
    pub unused_obstacles: Vec<String>,
}

/// The resolved pairs, by name, in a stable order.
pub(crate) struct NamedPairs {
    pub pairs: Vec<(NamedBody, NamedBody, PairOrigin)>,
    /// Thresholds of each pair (same order): its group's or obstacle's, overridden key by key by
    /// its `pair_thresholds` entry.
    pub thresholds: Vec<DistanceThresholds>,
    pub report: PairsReport,
}

fn key(a: &str, b: &str) -> (String, String) {
    if a <= b {
        (a.to_string(), b.to_string())
    } else {
        (b.to_string(), a.to_string())
    }
}

pub(crate) fn resolve_pairs(
    model: &RobotModel,
    cfg: &SceneConfig,
    srdf: &[DisabledPair],
) -> Result<NamedPairs, ConfigError> {
    let all_links: Vec<String> = model.link_names().iter().map(|s| s.to_string()).collect();
    let collision_links: Vec<String> = model.collision_links().iter().map(|s| s.to_string()).collect();
    let has_collision: HashSet<&str> = collision_links.iter().map(String::as_str).collect();
    let origin = || cfg.origin.clone();
    let check = |field: String, name: &str| -> Result<(), ConfigError> {
        if !model.has_link(name) {
            return Err(ConfigError::UnknownLink {
                origin: origin(),
                field,
                name: name.to_string(),
                valid: all_links.clone(),
            });
        }
        if !has_collision.contains(name) {
            return Err(ConfigError::NoCollision {
                origin: origin(),
                field,
                name: name.to_string(),
                valid: collision_links.clone(),
            });
        }
        Ok(())
    };

    let mut seen: HashSet<(String, String)> = HashSet::new();
    let mut pairs = Vec::new();
    let mut thresholds = Vec::new();
    let mut report = PairsReport::default();

    for (i, [a, b]) in cfg.pairs.iter().enumerate() {
        check(format!("pairs[{i}][0]"), a)?;
        check(format!("pairs[{i}][1]"), b)?;
        if a == b {
            return Err(ConfigError::SelfPair { origin: origin(), field: format!("pairs[{i}]"), name: a.clone() });
        }
        if seen.insert(key(a, b)) {
            pairs.push((NamedBody::Link(a.clone()), NamedBody::Link(b.clone()), PairOrigin::Explicit));
            thresholds.push(DistanceThresholds::default());
            report.explicit += 1;
        }
    }

    let adjacent: HashSet<(String, String)> = model.adjacent_pairs().into_iter().map(|(a, b)| key(a, b)).collect();
    let mut srdf_disabled: HashSet<(String, String)> = HashSet::new();
    for d in srdf {
        for l in [&d.link1, &d.link2] {
            if !model.has_link(l) && !report.srdf_unknown.contains(l) {
                report.srdf_unknown.push(l.clone());
            }
        }
        srdf_disabled.insert(key(&d.link1, &d.link2));
    }
    let mut excluded: HashSet<(String, String)> = HashSet::new();
    for (i, [a, b]) in cfg.exclude.iter().enumerate() {
        for (k, n) in [(0, a), (1, b)] {
            if !model.has_link(n) {
                return Err(ConfigError::UnknownLink {
                    origin: origin(),
                    field: format!("exclude[{i}][{k}]"),
                    name: n.clone(),
                    valid: all_links.clone(),
                });
            }
        }
        excluded.insert(key(a, b));
    }

    for (gi, g) in cfg.groups.iter().enumerate() {
        let name = g.name.clone().unwrap_or_else(|| format!("group {gi}"));
        let links: Vec<String> = match &g.links {
            LinkSet::All => collision_links.clone(),
            LinkSet::List(l) => {
                for (k, n) in l.iter().enumerate() {
                    check(format!("groups[{gi}].links[{k}]"), n)?;
                }
                let mut uniq = Vec::new();
                for n in l {
                    if !uniq.contains(n) {
                        uniq.push(n.clone());
                    }
                }
                uniq
            }
        };
        let mut gr = GroupReport { name: name.clone(), links: links.len(), ..Default::default() };
        for i in 0..links.len() {
            for j in i + 1..links.len() {
                gr.candidates += 1;
                let k = key(&links[i], &links[j]);
                if g.skip_adjacent && adjacent.contains(&k) {
                    gr.removed_adjacent += 1;
                } else if g.use_srdf && srdf_disabled.contains(&k) {
                    gr.removed_srdf += 1;
                } else if excluded.contains(&k) {
                    gr.removed_excluded += 1;
                } else if !seen.insert(k) {
                    gr.duplicates += 1;
                } else {
                    gr.kept += 1;
                    pairs.push((
                        NamedBody::Link(links[i].clone()),
                        NamedBody::Link(links[j].clone()),
                        PairOrigin::Group(name.clone()),
                    ));
                    thresholds.push(g.thresholds());
                }
            }
        }
        report.groups.push(gr);
    }

    let mut obstacle_seen: HashMap<&str, usize> = HashMap::new();
    for (oi, o) in cfg.obstacles.iter().enumerate() {
        if o.frame != "world" && !model.has_link(&o.frame) {
            return Err(ConfigError::UnknownFrame {
                origin: origin(),
                field: format!("obstacles[{oi}].frame"),
                name: o.frame.clone(),
                valid: all_links.clone(),
            });
        }
        if model.has_link(&o.name) {
            return Err(ConfigError::Invalid {
                origin: origin(),
                field: format!("obstacles[{oi}].name"),
                message: format!("{:?} is also a link name; give the obstacle its own name", o.name),
            });
        }
        let links: Vec<String> = match &o.against {
            LinkSet::All => collision_links.clone(),
            LinkSet::List(l) => {
                for (k, n) in l.iter().enumerate() {
                    check(format!("obstacles[{oi}].against[{k}]"), n)?;
                }
                let mut uniq = Vec::new();
                for n in l {
                    if !uniq.contains(n) {
                        uniq.push(n.clone());
                    }
                }
                uniq
            }
        };
        let count = obstacle_seen.entry(o.name.as_str()).or_default();
        for l in links {
            pairs.push((NamedBody::Obstacle(o.name.clone()), NamedBody::Link(l), PairOrigin::Obstacle));
            thresholds.push(o.thresholds());
            report.obstacle_pairs += 1;
            *count += 1;
        }
        if *count == 0 {
            report.unused_obstacles.push(o.name.clone());
        }
    }
    apply_pair_thresholds(cfg, &pairs, &mut thresholds)?;
    Ok(NamedPairs { pairs, thresholds, report })
}

fn plain(n: &NamedBody) -> &str {
    match n {
        NamedBody::Link(s) | NamedBody::Obstacle(s) => s,
    }
}

/// Applies the config's `pair_thresholds` to the resolved pairs: each entry must name a
/// monitored pair (either order), once; the merged thresholds are checked again (a group's
/// warn_distance below a pair's stop_distance is an error of that pair).
fn apply_pair_thresholds(
    cfg: &SceneConfig,
    pairs: &[(NamedBody, NamedBody, PairOrigin)],
    thresholds: &mut [DistanceThresholds],
) -> Result<(), ConfigError> {
    let index: HashMap<(String, String), usize> =
        pairs.iter().enumerate().map(|(i, (a, b, _))| (key(plain(a), plain(b)), i)).collect();
    let mut done: HashMap<usize, usize> = HashMap::new();
    for (k, e) in cfg.pair_thresholds.iter().enumerate() {
        let [a, b] = &e.pair;
        let failed = |message: String| ConfigError::ThresholdPair {
            origin: cfg.origin.clone(),
            index: k,
            a: a.clone(),
            b: b.clone(),
            message,
        };
        let Some(&i) = index.get(&key(a, b)) else {
            let valid: Vec<String> = pairs.iter().map(|(x, y, _)| format!("{}/{}", plain(x), plain(y))).collect();
            return Err(failed(format!(
                "is not a monitored pair; monitored pairs: {}",
                crate::limits::shown_names(&valid, 40)
            )));
        };
        if let Some(first) = done.insert(i, k) {
            return Err(failed(format!("is already given in pair_thresholds[{first}]")));
        }
        let merged = thresholds[i].overridden_by(e.thresholds());
        merged.check().map_err(|(key, message)| ConfigError::Threshold {
            origin: cfg.origin.clone(),
            place: format!("pair_thresholds[{k}] ({a} / {b}, with the values of its group or obstacle)"),
            key,
            message,
        })?;
        thresholds[i] = merged;
    }
    Ok(())
}
