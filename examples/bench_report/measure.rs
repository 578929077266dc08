//! The cases and methods of the report, and timing one method on one case.

use super::*;

#[derive(Clone)]
pub(crate) struct Case {
    pub(crate) id: String,
    pub(crate) a: ConvexPolyhedron,
    pub(crate) b: ConvexPolyhedron,
    pub(crate) pa: Isometry3<f64>,
    pub(crate) pb: Isometry3<f64>,
}

impl Case {
    pub(crate) fn new(
        id: impl Into<String>,
        a: &ConvexPolyhedron,
        pa: Isometry3<f64>,
        b: &ConvexPolyhedron,
        pb: Isometry3<f64>,
    ) -> Self {
        Case { id: id.into(), a: a.clone(), b: b.clone(), pa, pb }
    }
    pub(crate) fn scale(&self) -> f64 {
        self.a.size().max(self.b.size())
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub(crate) enum Method {
    QldpaCold,
    QldpaWarm,
    Sa6,
    Sa10,
    Exhaustive,
    ParryF64,
    ParryF32,
    /// parry3d-f64 `query::contact` (GJK, then EPA when the shapes overlap): penetration only.
    ParryEpa,
    Coal,
}

impl Method {
    pub(crate) fn name(self) -> &'static str {
        match self {
            Method::QldpaCold => "QLDPA",
            Method::QldpaWarm => "QLDPA warm",
            Method::Sa6 => "SA eps=1e-6",
            Method::Sa10 => "SA eps=1e-10",
            Method::Exhaustive => "exhaustive",
            Method::ParryF64 => "parry3d-f64 GJK",
            Method::ParryF32 => "parry3d (f32) GJK",
            Method::ParryEpa => "parry3d-f64 EPA",
            Method::Coal => "Coal (Python)",
        }
    }
}

/// One method on one case.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Measured {
    pub(crate) time_ns: f64,
    pub(crate) distance: f64,
    /// Polygon distances (QLDPA) or iterations (SA).
    pub(crate) work: u32,
    pub(crate) exit_ok: bool,
}

pub(crate) struct Timer {
    pub(crate) repeat: usize,
    pub(crate) batch: usize,
}

impl Timer {
    /// Median over `repeat` batches of `batch` calls, per call.
    pub(crate) fn time<F: FnMut()>(&self, mut f: F) -> f64 {
        f();
        let mut v: Vec<f64> = (0..self.repeat)
            .map(|_| {
                let t0 = Instant::now();
                for _ in 0..self.batch {
                    f();
                }
                t0.elapsed().as_nanos() as f64 / self.batch as f64
            })
            .collect();
        v.sort_by(|x, y| x.total_cmp(y));
        v[v.len() / 2]
    }
}

pub(crate) struct Parry {
    pub(crate) a64: parry3d_f64::shape::ConvexPolyhedron,
    pub(crate) b64: parry3d_f64::shape::ConvexPolyhedron,
    pub(crate) a32: parry3d::shape::ConvexPolyhedron,
    pub(crate) b32: parry3d::shape::ConvexPolyhedron,
}

pub(crate) fn parry_shapes(c: &Case) -> Option<Parry> {
    let v64 = |b: &ConvexPolyhedron| {
        b.vertices().iter().map(|p| parry3d_f64::math::Vector::new(p.x, p.y, p.z)).collect::<Vec<_>>()
    };
    let v32 = |b: &ConvexPolyhedron| {
        b.vertices().iter().map(|p| parry3d::math::Vector::new(p.x as f32, p.y as f32, p.z as f32)).collect::<Vec<_>>()
    };
    Some(Parry {
        a64: parry3d_f64::shape::ConvexPolyhedron::from_convex_hull(&v64(&c.a))?,
        b64: parry3d_f64::shape::ConvexPolyhedron::from_convex_hull(&v64(&c.b))?,
        a32: parry3d::shape::ConvexPolyhedron::from_convex_hull(&v32(&c.a))?,
        b32: parry3d::shape::ConvexPolyhedron::from_convex_hull(&v32(&c.b))?,
    })
}

pub(crate) fn pose64(p: &Isometry3<f64>) -> parry3d_f64::math::Pose {
    let t = p.translation.vector;
    let q = p.rotation.quaternion();
    parry3d_f64::math::Pose::from_parts(
        parry3d_f64::math::Vector::new(t.x, t.y, t.z),
        parry3d_f64::math::Rotation::from_xyzw(q.i, q.j, q.k, q.w),
    )
}

pub(crate) fn pose32(p: &Isometry3<f64>) -> parry3d::math::Pose {
    let t = p.translation.vector;
    let q = p.rotation.quaternion();
    parry3d::math::Pose::from_parts(
        parry3d::math::Vector::new(t.x as f32, t.y as f32, t.z as f32),
        parry3d::math::Rotation::from_xyzw(q.i as f32, q.j as f32, q.k as f32, q.w as f32).normalize(),
    )
}

/// Runs `methods` on `case` (Coal is filled in later from the Python run).
pub(crate) fn measure(case: &Case, methods: &[Method], timer: &Timer) -> BTreeMap<Method, Measured> {
    let mut out = BTreeMap::new();
    let p = QueryParams::default();
    let parry = if methods.iter().any(|m| matches!(m, Method::ParryF64 | Method::ParryF32)) {
        parry_shapes(case)
    } else {
        None
    };
    for &m in methods {
        let r = match m {
            Method::QldpaCold => {
                let r = qldpa_distance(&case.a, &case.pa, &case.b, &case.pb, &p, None);
                let t = timer.time(|| {
                    black_box(qldpa_distance(&case.a, &case.pa, &case.b, &case.pb, &p, None));
                });
                Measured {
                    time_ns: t,
                    distance: r.distance,
                    work: r.stats.polygon_distances,
                    exit_ok: r.exit.is_exact(),
                }
            }
            Method::QldpaWarm => {
                let cold = qldpa_distance(&case.a, &case.pa, &case.b, &case.pb, &p, None);
                let w = Some(WarmStart::from(&cold));
                let r = qldpa_distance(&case.a, &case.pa, &case.b, &case.pb, &p, w);
                let t = timer.time(|| {
                    black_box(qldpa_distance(&case.a, &case.pa, &case.b, &case.pb, &p, w));
                });
                Measured {
                    time_ns: t,
                    distance: r.distance,
                    work: r.stats.polygon_distances,
                    exit_ok: r.exit.is_exact(),
                }
            }
            Method::Sa6 | Method::Sa10 => {
                let sp = QueryParams { eps: if m == Method::Sa6 { 1e-6 } else { 1e-10 }, ..p };
                let r = swap_distance(&case.a, &case.pa, &case.b, &case.pb, &sp);
                let t = timer.time(|| {
                    black_box(swap_distance(&case.a, &case.pa, &case.b, &case.pb, &sp));
                });
                Measured {
                    time_ns: t,
                    distance: r.distance,
                    work: r.stats.swap_iterations,
                    exit_ok: r.exit != Exit::IterationLimit,
                }
            }
            Method::Exhaustive => {
                let r = exhaustive_distance(&case.a, &case.pa, &case.b, &case.pb);
                let small = Timer { repeat: 3, batch: 1 };
                let t = small.time(|| {
                    black_box(exhaustive_distance(&case.a, &case.pa, &case.b, &case.pb));
                });
                Measured { time_ns: t, distance: r.distance, work: r.stats.polygon_distances, exit_ok: true }
            }
            Method::ParryF64 => {
                let Some(s) = parry.as_ref() else { continue };
                let (p1, p2) = (pose64(&case.pa), pose64(&case.pb));
                let d = parry3d_f64::query::distance(&p1, &s.a64, &p2, &s.b64).map(|x| x.distance).unwrap_or(f64::NAN);
                let t = timer.time(|| {
                    black_box(parry3d_f64::query::distance(&p1, &s.a64, &p2, &s.b64).ok());
                });
                Measured { time_ns: t, distance: d, work: 0, exit_ok: true }
            }
            Method::ParryF32 => {
                let Some(s) = parry.as_ref() else { continue };
                let (p1, p2) = (pose32(&case.pa), pose32(&case.pb));
                let d =
                    parry3d::query::distance(&p1, &s.a32, &p2, &s.b32).map(|x| x.distance as f64).unwrap_or(f64::NAN);
                let t = timer.time(|| {
                    black_box(parry3d::query::distance(&p1, &s.a32, &p2, &s.b32).ok());
                });
                Measured { time_ns: t, distance: d, work: 0, exit_ok: true }
            }
            Method::Coal | Method::ParryEpa => continue,
        };
        out.insert(m, r);
    }
    out
}

/// Reference distance: the exhaustive oracle when affordable, else QLDPA with its certificate
/// (a separating slab proving the distance; independent of how QLDPA got there).
pub(crate) fn reference(case: &Case) -> (f64, &'static str) {
    if case.a.num_faces() * case.b.num_faces() <= 200_000 {
        (exhaustive_distance(&case.a, &case.pa, &case.b, &case.pb).distance, "exhaustive")
    } else {
        let r = qldpa_distance(&case.a, &case.pa, &case.b, &case.pb, &QueryParams::default(), None);
        let c = certify(&case.a, &case.pa, &case.b, &case.pb, &r);
        assert!(c.holds, "{}: reference certificate fails: {c:?}", case.id);
        (r.distance, "certificate")
    }
}
