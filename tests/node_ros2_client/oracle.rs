//! The demo robot as the peer sees it, and the checks of every published pair against
//! `exhaustive_distance` on the scene's hulls at the poses sent.

use super::*;

pub(crate) struct Robot {
    pub(crate) scene: Arc<Scene>,
    /// (parent link, child link, fixed) of every URDF joint.
    pub(crate) joints: Vec<(String, String, bool)>,
}

impl Robot {
    pub(crate) fn load() -> Robot {
        let scene = Arc::new(Scene::load(Some(&repo().join(URDF)), &repo().join(CONFIG)).expect("load the demo scene"));
        let urdf = urdf_rs::read_file(repo().join(URDF)).expect("read the demo URDF");
        let joints = urdf
            .joints
            .iter()
            .map(|j| (j.parent.link.clone(), j.child.link.clone(), matches!(j.joint_type, urdf_rs::JointType::Fixed)))
            .collect();
        let r = Robot { scene, joints };
        assert!(r.scene.pairs().len() >= 10, "the demo monitors {} pairs", r.scene.pairs().len());
        r
    }

    pub(crate) fn dof(&self) -> usize {
        self.scene.kinematics().expect("kinematics").joint_names().len()
    }

    pub(crate) fn poses(&self, q: &[f64]) -> LinkPoses {
        self.scene.kinematics().expect("kinematics").forward(q).expect("forward kinematics")
    }

    /// robot_state_publisher's messages for `poses`: the fixed joints (static) or the moving
    /// ones, every transform stamped `stamp_ns`.
    pub(crate) fn tf(&self, poses: &LinkPoses, stamp_ns: i64, fixed: bool) -> TFMessage {
        let transforms = self
            .joints
            .iter()
            .filter(|j| j.2 == fixed)
            .map(|(p, c, _)| {
                let rel = poses.get(p).expect("parent pose").inverse() * poses.get(c).expect("child pose");
                transform(p, c, &rel, stamp_ns)
            })
            .collect();
        TFMessage { transforms }
    }

    pub(crate) fn names(&self, pair: usize) -> (String, bool, String, bool) {
        let p = &self.scene.pairs()[pair];
        let name = |id: BodyId| match id {
            BodyId::Link(i) => (self.scene.links()[i].name.clone(), false),
            BodyId::Obstacle(i) => (self.scene.obstacles()[i].name.clone(), true),
        };
        let ((a, ao), (b, bo)) = (name(p.a), name(p.b));
        (a, ao, b, bo)
    }

    /// Whether a body's pose depends on a /tf transform (every link but the root, obstacles in
    /// a moving link's frame).
    pub(crate) fn moves(&self, id: BodyId) -> bool {
        match id {
            BodyId::Link(i) => self.scene.links()[i].name != FIXED,
            BodyId::Obstacle(i) => !matches!(self.scene.obstacles()[i].frame.as_str(), "world" | FIXED),
        }
    }

    pub(crate) fn pair_moves(&self, pair: usize) -> bool {
        let p = &self.scene.pairs()[pair];
        self.moves(p.a) || self.moves(p.b)
    }

    pub(crate) fn oracle(&self, pair: usize, poses: &LinkPoses) -> (DistanceResult, [Isometry3<f64>; 2]) {
        let p = &self.scene.pairs()[pair];
        let pa = self.scene.body_pose(p.a, poses).expect("pose of body a");
        let pb = self.scene.body_pose(p.b, poses).expect("pose of body b");
        (exhaustive_distance(self.scene.hull(p.a), &pa, self.scene.hull(p.b), &pb), [pa, pb])
    }

    /// The configuration is usable for exact comparisons: no pair at (or within 1e-6 of)
    /// contact, where the status would be a matter of rounding.
    pub(crate) fn assert_clear_of_contact(&self, q: &[f64], label: &str) -> BTreeSet<u8> {
        let poses = self.poses(q);
        let mut statuses = BTreeSet::new();
        for i in 0..self.scene.pairs().len() {
            let (o, _) = self.oracle(i, &poses);
            assert!(
                o.status != ContactStatus::Touching && (o.distance == 0.0 || o.distance > 1e-6),
                "test configuration {label} puts pair {i} {:?} at contact ({:?}, {:e}): choose another",
                self.names(i),
                o.status,
                o.distance
            );
            statuses.insert(status_code(o.status));
        }
        statuses
    }
}

pub(crate) fn status_code(s: ContactStatus) -> u8 {
    match s {
        ContactStatus::Separated => PairDistance::STATUS_SEPARATED,
        ContactStatus::Touching => PairDistance::STATUS_TOUCHING,
        ContactStatus::Overlapping => PairDistance::STATUS_OVERLAPPING,
        ContactStatus::ContainedAInB | ContactStatus::ContainedBInA => PairDistance::STATUS_CONTAINED,
    }
}

pub(crate) fn p3(p: &Point) -> Point3<f64> {
    Point3::new(p.x, p.y, p.z)
}

pub(crate) fn stamp_ns(h: &Header) -> i64 {
    h.stamp.sec as i64 * 1_000_000_000 + h.stamp.nanosec as i64
}

pub(crate) fn wall_ns() -> i64 {
    std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).expect("clock after 1970").as_nanos() as i64
}

/// Checks one computed pair against the oracle at `poses`.
pub(crate) fn check_computed(robot: &Robot, p: &PairDistance, pair: usize, poses: &LinkPoses, ctx: &str) {
    let (o, [pa, pb]) = robot.oracle(pair, poses);
    let ctx = format!("{ctx}, pair {} / {}", p.body_a, p.body_b);
    assert_eq!(
        p.status,
        status_code(o.status),
        "{ctx}: status (oracle {:?}, distance {:e})\n{p:?}",
        o.status,
        o.distance
    );
    assert_eq!(p.a_inside_b, o.status == ContactStatus::ContainedAInB, "{ctx}: a_inside_b\n{p:?}");
    assert!(
        (p.distance - o.distance).abs() <= TOL,
        "{ctx}: distance {:e} vs oracle {:e}\n{p:?}",
        p.distance,
        o.distance
    );
    assert!(p.exact, "{ctx}: not flagged exact (exit {:?})", p.exit);
    let sp = &robot.scene.pairs()[pair];
    let want_err = robot.scene.approximation_error(sp.a) + robot.scene.approximation_error(sp.b);
    assert!(
        (p.approximation_error - want_err).abs() <= 1e-12,
        "{ctx}: approximation_error {} vs {want_err}",
        p.approximation_error
    );
    let (ha_hull, hb_hull) = (robot.scene.hull(sp.a), robot.scene.hull(sp.b));
    let (wa, wb) = (p3(&p.point_a), p3(&p.point_b));
    let ha = ha_hull.max_face_height(&pa.inverse_transform_point(&wa));
    let hb = hb_hull.max_face_height(&pb.inverse_transform_point(&wb));
    assert!(ha <= TOL && hb <= TOL, "{ctx}: witness points outside their hulls (heights {ha:e}, {hb:e})\n{p:?}");
    let gap = (wb - wa).norm();
    // Every computed status: a unit normal and point_b - point_a = signed_distance · normal.
    let n = nalgebra::Vector3::new(p.normal.x, p.normal.y, p.normal.z);
    assert!((n.norm() - 1.0).abs() <= 1e-9, "{ctx}: normal not unit: {n:?}\n{p:?}");
    assert!(
        ((wb - wa) - p.signed_distance * n).norm() <= TOL,
        "{ctx}: point_b - point_a is not signed_distance · normal\n{p:?}"
    );
    if o.status.penetrates() {
        // Minus the depth of the exhaustive depth oracle; the deepest points on the boundaries.
        let (depth, _) = exhaustive_depth(ha_hull, &pa, hb_hull, &pb);
        assert!(
            (p.signed_distance + depth).abs() <= TOL,
            "{ctx}: signed distance {:e} vs oracle depth {depth:e}\n{p:?}",
            p.signed_distance
        );
        assert!(ha >= -TOL && hb >= -TOL, "{ctx}: deepest points not on the hull boundaries ({ha:e}, {hb:e})\n{p:?}");
    } else {
        assert_eq!(p.signed_distance.to_bits(), p.distance.to_bits(), "{ctx}: signed distance of a pair apart\n{p:?}");
    }
    match o.status {
        ContactStatus::Separated => {
            assert!(
                ha >= -TOL && hb >= -TOL,
                "{ctx}: witness points not on the hull boundaries ({ha:e}, {hb:e})\n{p:?}"
            );
            assert!(
                (gap - p.distance).abs() <= TOL,
                "{ctx}: |point_b - point_a| = {gap:e} but distance {:e}",
                p.distance
            );
            let n = nalgebra::Vector3::new(p.normal.x, p.normal.y, p.normal.z);
            assert!((n.norm() - 1.0).abs() <= 1e-9, "{ctx}: normal not unit: {n:?}");
            assert!((n - (wb - wa) / gap).norm() <= 1e-6, "{ctx}: normal {n:?} not along point_b - point_a");
            // The oracle's witness points are where the minimum is: ours are that far apart too.
            assert!(((o.point_b - o.point_a).norm() - gap).abs() <= TOL, "{ctx}: witness gap {gap:e} vs oracle's");
        }
        ContactStatus::Overlapping => {
            assert_eq!(p.distance, 0.0, "{ctx}: overlapping with distance {}", p.distance);
            assert!((gap + p.signed_distance).abs() <= TOL, "{ctx}: deepest points {gap:e} apart\n{p:?}");
        }
        ContactStatus::ContainedAInB | ContactStatus::ContainedBInA => {
            assert_eq!(p.distance, 0.0, "{ctx}: contained with distance {}", p.distance)
        }
        ContactStatus::Touching => unreachable!("configurations at contact are refused by assert_clear_of_contact"),
    }
}

pub(crate) fn check_not_computed(p: &PairDistance, ctx: &str) {
    assert!(
        p.distance.is_nan()
            && p.signed_distance.is_nan()
            && p.point_a.x.is_nan()
            && p.point_b.z.is_nan()
            && p.normal.y.is_nan(),
        "{ctx}: pair {} / {} without a distance (status {}) must carry NaN distances, points and normal\n{p:?}",
        p.body_a,
        p.body_b,
        p.status
    );
}

pub(crate) fn check_closest(m: &PairDistanceArray, ctx: &str) {
    // The smallest signed distance (the deepest overlap, if any).
    let computed: Vec<f64> = m.pairs.iter().filter(|p| p.has_distance()).map(|p| p.signed_distance).collect();
    if computed.is_empty() {
        assert_eq!(m.closest_index, -1, "{ctx}: closest_index with no computed pair");
        return;
    }
    let min = computed.iter().copied().fold(f64::INFINITY, f64::min);
    assert!(
        m.closest_index >= 0 && (m.closest_index as usize) < m.pairs.len(),
        "{ctx}: closest_index {} out of range",
        m.closest_index
    );
    let c = &m.pairs[m.closest_index as usize];
    assert!(
        c.has_distance() && c.signed_distance == min,
        "{ctx}: closest_index {} has signed distance {} but the smallest is {min}",
        m.closest_index,
        c.signed_distance
    );
}

/// What a message must hold for the pairs `pairs` (scene indices, in message order).
#[derive(Clone, Copy, PartialEq, Debug)]
pub(crate) enum Expect {
    /// Every pair computed, equal to the oracle at the poses.
    Computed,
    /// Pairs that use /tf stale (NaN), the others computed.
    Stale,
    /// Pairs that use /tf without a pose yet (only /tf_static received), the others computed.
    Missing,
}

/// Checks a whole array against the oracle at `poses`; returns the number of computed pairs.
pub(crate) fn check_array(
    robot: &Robot,
    m: &PairDistanceArray,
    pairs: &[usize],
    poses: &LinkPoses,
    expect: Expect,
    warm: Option<bool>,
    ctx: &str,
) -> usize {
    assert_eq!(m.header.frame_id, FIXED, "{ctx}: header.frame_id");
    assert_eq!(m.pairs.len(), pairs.len(), "{ctx}: number of pairs");
    let mut computed = 0;
    for (p, &i) in m.pairs.iter().zip(pairs) {
        let (a, ao, b, bo) = robot.names(i);
        assert_eq!(
            (&p.body_a, p.body_a_is_obstacle, &p.body_b, p.body_b_is_obstacle),
            (&a, ao, &b, bo),
            "{ctx}: pair order / names"
        );
        if expect == Expect::Stale && robot.pair_moves(i) {
            assert_eq!(
                p.status,
                PairDistance::STATUS_POSE_STALE,
                "{ctx}: pair {a} / {b} uses /tf and should be stale\n{p:?}"
            );
            assert_eq!(p.exit, "pose_stale", "{ctx}: exit of stale pair {a} / {b}");
            assert!(
                p.pose_age > MAX_POSE_AGE,
                "{ctx}: stale pair {a} / {b} with pose_age {} <= {MAX_POSE_AGE}",
                p.pose_age
            );
            check_not_computed(p, ctx);
            continue;
        }
        if expect == Expect::Missing && robot.pair_moves(i) {
            assert_eq!(
                p.status,
                PairDistance::STATUS_POSE_MISSING,
                "{ctx}: pair {a} / {b} uses /tf, none received yet\n{p:?}"
            );
            assert_eq!(p.exit, "pose_missing", "{ctx}: exit of pair {a} / {b} without a pose");
            check_not_computed(p, ctx);
            continue;
        }
        check_computed(robot, p, i, poses, ctx);
        if let Some(w) = warm {
            assert_eq!(p.warm_started, w, "{ctx}: pair {a} / {b}: warm_started");
        }
        if !robot.pair_moves(i) {
            assert_eq!(p.pose_age, 0.0, "{ctx}: pair {a} / {b} uses no /tf transform, yet pose_age {}", p.pose_age);
        }
        computed += 1;
    }
    check_closest(m, ctx);
    computed
}
