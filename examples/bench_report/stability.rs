//! The stability map: near-degenerate families where GJK and the swap algorithm fail.

use super::*;

/// Adversarial families: each entry is (family, cases, analytic distance or None).
pub(crate) fn stability_families(quick: bool) -> Vec<(&'static str, Vec<Case>)> {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let n = if quick { 4 } else { 40 };
    let cube = parallelepiped(0.5, 0.5, 0.5);
    let small = parallelepiped(0.1, 0.1, 0.1);
    let ico = icosahedron(0.3);
    let rot = |rng: &mut rand_chacha::ChaCha8Rng| {
        [rng.random_range(-3.0..3.0), rng.random_range(-3.0..3.0), rng.random_range(-3.0..3.0)]
    };
    let mut fam: Vec<(&'static str, Vec<Case>)> = Vec::new();
    let mut v = Vec::new();
    for k in 0..n {
        let m = pose([0.0; 3], rot(&mut rng));
        v.push(Case::new(format!("touch/{k}"), &cube, m, &cube, m * pose([0.3, -0.2, 1.0], [0.0, 0.0, 0.0])));
    }
    fam.push(("touching faces", v));
    let mut v = Vec::new();
    for k in 0..n {
        let gap = 10f64.powi(-(3 + (k % 7)));
        let m = pose([0.0; 3], rot(&mut rng));
        v.push(Case::new(format!("parallel/{k}"), &cube, m, &cube, m * pose([0.2, 0.1, 1.0 + gap], [0.0, 0.0, 0.0])));
    }
    fam.push(("parallel faces, gaps 1e-3..1e-9", v));
    let mut v = Vec::new();
    for k in 0..n {
        let m = pose([0.0; 3], rot(&mut rng));
        v.push(Case::new(format!("contain/{k}"), &ico, m, &small, m * pose([0.05, -0.02, 0.01], rot(&mut rng))));
    }
    fam.push(("containment", v));
    let mut v = Vec::new();
    for k in 0..n {
        let depth = 10f64.powi(-(3 + (k % 7)));
        let m = pose([0.0; 3], rot(&mut rng));
        v.push(Case::new(format!("overlap/{k}"), &cube, m, &cube, m * pose([0.2, 0.1, 1.0 - depth], [0.0, 0.0, 0.0])));
    }
    fam.push(("slight overlap 1e-3..1e-9", v));
    let mut v = Vec::new();
    for k in 0..n {
        let off = [1e6, -1e6, 1e6];
        v.push(Case::new(
            format!("offset/{k}"),
            &ico,
            pose(off, rot(&mut rng)),
            &cube,
            pose([off[0] + 1.2, off[1] + 0.1, off[2]], rot(&mut rng)),
        ));
    }
    fam.push(("offset 1e6", v));
    let tiny = parallelepiped(1e-4, 1e-4, 1e-4);
    let mut v = Vec::new();
    for k in 0..n {
        let gap = 10f64.powi(-(6 + (k % 4)));
        let m = pose([0.0; 3], rot(&mut rng));
        v.push(Case::new(format!("tiny/{k}"), &tiny, m, &tiny, m * pose([3e-5, 0.0, 2e-4 + gap], [0.0, 0.0, 0.0])));
    }
    fam.push(("size 1e-4, gaps 1e-6..1e-9", v));
    let flat = convex_hull(&[
        Point3::new(-1.0, -1.0, 0.0),
        Point3::new(1.0, -1.0, 0.0),
        Point3::new(1.0, 1.0, 0.0),
        Point3::new(-1.0, 1.0, 0.0),
    ])
    .unwrap();
    let needle = convex_hull(&[Point3::new(0.0, 0.0, -1.0), Point3::new(0.0, 0.0, 1.0)]).unwrap();
    let mut v = Vec::new();
    for k in 0..n {
        let (a, b) = if k % 2 == 0 { (&flat, &needle) } else { (&needle, &cube) };
        v.push(Case::new(
            format!("flat/{k}"),
            a,
            pose([0.0; 3], rot(&mut rng)),
            b,
            pose([rng.random_range(-2.0..2.0), 0.3, 1.5], rot(&mut rng)),
        ));
    }
    fam.push(("flat and needle bodies", v));
    let mut v = Vec::new();
    for k in 0..n {
        let pts: Vec<Point3<f64>> = (0..40)
            .map(|i| {
                let th = i as f64 * 0.157;
                Point3::new(th.cos(), th.sin(), if i % 3 == 0 { 1e-9 } else { 0.0 })
            })
            .collect();
        let thin = convex_hull(&pts).unwrap();
        let gap = 10f64.powi(-(3 + (k % 6)));
        v.push(Case::new(
            format!("coplanar/{k}"),
            &thin,
            Isometry3::identity(),
            &thin,
            pose([0.3, 0.1, 1e-9 + gap], [0.0, 0.0, 0.0]),
        ));
    }
    fam.push(("nearly coplanar clouds", v));
    fam
}

#[derive(Default, Clone, Copy)]
pub(crate) struct Failures {
    pub(crate) wrong: usize,
    pub(crate) nan: usize,
    pub(crate) panicked: usize,
    pub(crate) limit: usize,
    pub(crate) silent_zero: usize,
    pub(crate) cases: usize,
}

pub(crate) fn stability(
    quick: bool,
    methods: &[Method],
    coal: &CoalResults,
) -> Vec<(&'static str, BTreeMap<Method, Failures>)> {
    let timer = Timer { repeat: 1, batch: 1 };
    let mut rows = Vec::new();
    for (family, cases) in stability_families(quick) {
        let mut row: BTreeMap<Method, Failures> = BTreeMap::new();
        for case in &cases {
            let oracle = exhaustive_distance(&case.a, &case.pa, &case.b, &case.pb);
            let separated = oracle.status == ContactStatus::Separated;
            let tol = 1e-9 * case.scale().max(oracle.distance);
            let mut results: Vec<(Method, Result<Measured, ()>)> = Vec::new();
            for &m in methods {
                let r =
                    std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| measure(case, &[m], &timer).remove(&m)));
                match r {
                    Ok(Some(x)) => results.push((m, Ok(x))),
                    Ok(None) => {}
                    Err(_) => results.push((m, Err(()))),
                }
            }
            match coal.get(&case.id) {
                Some(&(_, t)) if t.is_nan() => results.push((Method::Coal, Err(()))),
                Some(&(d, _)) => {
                    results.push((Method::Coal, Ok(Measured { time_ns: 0.0, distance: d, work: 0, exit_ok: true })))
                }
                None => {}
            }
            for (m, r) in results {
                let f = row.entry(m).or_default();
                f.cases += 1;
                match r {
                    Err(()) => f.panicked += 1,
                    Ok(x) if x.distance.is_nan() => f.nan += 1,
                    Ok(x) => {
                        if !x.exit_ok {
                            f.limit += 1;
                        }
                        if separated && x.distance == 0.0 {
                            f.silent_zero += 1;
                        } else if (x.distance - oracle.distance).abs() > tol {
                            f.wrong += 1;
                        }
                    }
                }
            }
        }
        rows.push((family, row));
    }
    rows
}
