//! Tables and summaries of `docs/benchmarks.md` (the speed–accuracy chart is in `chart.rs`).

use super::*;

pub(crate) fn us(ns: f64) -> String {
    if ns.is_nan() {
        "–".into()
    } else if ns >= 100_000.0 {
        format!("{:.0}", ns / 1000.0)
    } else {
        format!("{:.2}", ns / 1000.0)
    }
}

pub(crate) fn median(mut v: Vec<f64>) -> f64 {
    v.retain(|x| !x.is_nan());
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

pub(crate) fn machine() -> String {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .map(|l| l.split(':').nth(1).unwrap_or("").trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into());
    let cores = std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1);
    let rustc = Command::new("rustc")
        .arg("--version")
        .output()
        .ok()
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_default();
    format!("{cpu}, {cores} cores (shared), {rustc}")
}

/// Per-method statistics over a set of cases: median time, worst and median relative error.
#[derive(Clone, Copy)]
pub(crate) struct Summary {
    pub(crate) time: f64,
    pub(crate) worst_err: f64,
    pub(crate) median_err: f64,
}

pub(crate) struct Row {
    pub(crate) label: String,
    pub(crate) n: usize,
    pub(crate) per_method: BTreeMap<Method, Summary>,
    pub(crate) ndp: f64,
    pub(crate) sa_iters: f64,
}

pub(crate) fn summarise(
    label: String,
    n: usize,
    cases: &[Case],
    methods: &[Method],
    timer: &Timer,
    coal: &CoalResults,
) -> Row {
    let mut times: BTreeMap<Method, Vec<f64>> = BTreeMap::new();
    let mut errs: BTreeMap<Method, Vec<f64>> = BTreeMap::new();
    let (mut ndp, mut iters) = (Vec::new(), Vec::new());
    for c in cases {
        let (reference, _) = reference(c);
        let mut res = measure(c, methods, timer);
        if let Some(&(d, t)) = coal.get(&c.id).filter(|x| !x.1.is_nan()) {
            res.insert(Method::Coal, Measured { time_ns: t, distance: d, work: 0, exit_ok: true });
        }
        for (m, r) in res {
            times.entry(m).or_default().push(r.time_ns);
            errs.entry(m).or_default().push((r.distance - reference).abs() / c.scale());
            if m == Method::QldpaCold {
                ndp.push(r.work as f64);
            }
            if m == Method::Sa6 {
                iters.push(r.work as f64);
            }
        }
    }
    let per_method = times
        .into_iter()
        .map(|(m, t)| {
            let e = errs.remove(&m).unwrap_or_default();
            let worst = e.iter().cloned().fold(0.0, f64::max);
            (m, Summary { time: median(t), worst_err: worst, median_err: median(e) })
        })
        .collect();
    Row { label, n, per_method, ndp: median(ndp), sa_iters: median(iters) }
}

pub(crate) fn table(rows: &[Row], methods: &[Method], out: &mut String) {
    write!(out, "| case | N |").unwrap();
    for m in methods {
        write!(out, " {} µs |", m.name()).unwrap();
    }
    writeln!(out, " NDP | SA iterations | worst error QLDPA | worst error parry-f64 | worst error Coal |").unwrap();
    write!(out, "|---|---:|").unwrap();
    for _ in methods {
        write!(out, "---:|").unwrap();
    }
    writeln!(out, "---:|---:|---:|---:|---:|").unwrap();
    for r in rows {
        write!(out, "| {} | {} |", r.label, r.n).unwrap();
        for m in methods {
            write!(out, " {} |", r.per_method.get(m).map_or("–".into(), |s| us(s.time))).unwrap();
        }
        let e = |m: Method| r.per_method.get(&m).map_or("–".into(), |s| format!("{:.1e}", s.worst_err));
        writeln!(
            out,
            " {:.0} | {:.0} | {} | {} | {} |",
            r.ndp,
            r.sa_iters,
            e(Method::QldpaCold),
            e(Method::ParryF64),
            e(Method::Coal)
        )
        .unwrap();
    }
}

pub(crate) fn ratio(x: f64, y: f64) -> f64 {
    x / y
}

pub(crate) fn verdict(ok: bool) -> &'static str {
    if ok {
        "**met**"
    } else {
        "**not met**"
    }
}
