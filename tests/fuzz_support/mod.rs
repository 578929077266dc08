//! Fuzzing harness of `tests/fuzz_inputs.rs`: one target per input surface, each run in its own
//! child process, every case checked for a panic, a hang and its memory.
//!
//! Why a child process per target: a stack overflow (a URDF nested 20 000 deep) or an abort is
//! not a panic, `catch_unwind` cannot stop it, and it would end every other target of the binary
//! with it. The parent (the `#[test]` as libtest runs it) re-executes the test binary for that one
//! test with `LDM_FUZZ_CHILD=<target>`, reads the child's report lines, and when the child dies
//! (signal, or it stops itself on a hang or the memory cap) records the case that killed it (the
//! child writes each case to `target/fuzz/<target>/in-flight.bin` before running it) and starts
//! a new child at the next case. The counting allocator thus also sees only one target.
//!
//! In the child, cases run one at a time on a worker thread (8 MiB stack, as a main thread):
//! - a panic is caught (`catch_unwind`), recorded with its message, and the run goes on;
//! - a case still running after the case timeout (10 s, `LDM_FUZZ_CASE_TIMEOUT`) is a hang;
//! - a case whose allocations take the bytes in use more than the cap (512 MiB,
//!   `LDM_FUZZ_MEMORY_CAP_MIB`) above what was in use before it is stopped there (the worker
//!   parks inside the allocator, see [`alloc`]).
//!
//! Cases are deterministic: case `i` of seed `s` is mutated by a ChaCha8 generator seeded from
//! `(s, i)`, so `LDM_FUZZ_SEED=s` reproduces a run, and every failure's bytes are written to
//! `target/fuzz/<target>/` (`LDM_FUZZ_REPLAY=<file>` runs one such file through its target).
//!
//! Budget per target: `LDM_FUZZ_CASES` cases (default: the target's) and `LDM_FUZZ_SECONDS`
//! seconds (default 20), whichever ends first. See docs/fuzzing.md.
#![allow(dead_code)]

pub mod alloc;
pub mod mutate;

use std::cell::RefCell;
use std::collections::BTreeMap;
use std::io::{BufRead, BufReader, Read};
use std::panic::AssertUnwindSafe;
use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::sync::mpsc;
use std::sync::Arc;
use std::time::{Duration, Instant};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// What a case did, as the target judges it.
#[derive(Clone, Debug)]
pub enum Outcome {
    /// The input was accepted and the result is sound.
    Accepted,
    /// The input was refused with this error (the expected fate of most mutants).
    Rejected(String),
    /// Accepted, but the result breaks a promise (a non-finite distance, an empty error): a bug.
    Wrong(String),
}

pub type CheckFn = dyn Fn(&[u8]) -> Outcome + Send + Sync;
pub type MutateFn = dyn Fn(&mut ChaCha8Rng, &[u8], &[Vec<u8>]) -> Vec<u8>;

/// One input surface.
pub struct Target {
    /// Also the `#[test]` function's name.
    pub name: &'static str,
    /// Valid inputs; each must be [`Outcome::Accepted`] unmutated (else the harness is broken).
    pub seeds: Vec<Vec<u8>>,
    pub mutate: Box<MutateFn>,
    pub check: Arc<CheckFn>,
    /// Cases of the default run (the time budget may end it sooner).
    pub default_cases: u64,
}

const CHILD_ENV: &str = "LDM_FUZZ_CHILD";
const START_ENV: &str = "LDM_FUZZ_START_CASE";
const END_ENV: &str = "LDM_FUZZ_END_CASE";
const DEADLINE_ENV: &str = "LDM_FUZZ_CHILD_SECONDS";
/// Report lines of the child.
const FAIL_LINE: &str = "FUZZ-FAILURE ";
const STATS_LINE: &str = "FUZZ-STATS ";
/// Default seed of the run (any fixed value: runs are reproducible).
const DEFAULT_SEED: u64 = 0x1d10_2026;
/// A target stops after this many distinct failures, or this many child restarts.
const MAX_DISTINCT_FAILURES: usize = 12;
const MAX_CHILDREN: usize = 40;

fn env_f64(name: &str) -> Option<f64> {
    std::env::var(name).ok().and_then(|v| v.parse().ok())
}

fn env_u64(name: &str) -> Option<u64> {
    std::env::var(name).ok().and_then(|v| v.parse().ok())
}

pub fn seed() -> u64 {
    std::env::var("LDM_FUZZ_SEED")
        .ok()
        .and_then(|v| if let Some(h) = v.strip_prefix("0x") { u64::from_str_radix(h, 16).ok() } else { v.parse().ok() })
        .unwrap_or(DEFAULT_SEED)
}

fn case_timeout() -> Duration {
    Duration::from_secs_f64(env_f64("LDM_FUZZ_CASE_TIMEOUT").unwrap_or(10.0))
}

fn memory_cap() -> usize {
    (env_f64("LDM_FUZZ_MEMORY_CAP_MIB").unwrap_or(512.0) * 1024.0 * 1024.0) as usize
}

/// The repository root.
pub fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// `target/fuzz/<target>/`: reproducers, the in-flight case, work files.
pub fn work_dir(target: &str) -> PathBuf {
    let d = repo().join("target/fuzz").join(target);
    std::fs::create_dir_all(&d).unwrap_or_else(|e| panic!("create {}: {e}", d.display()));
    d
}

/// Reads a fixture of the repository.
pub fn fixture(rel: &str) -> Vec<u8> {
    std::fs::read(repo().join(rel)).unwrap_or_else(|e| panic!("read fixture {rel}: {e}"))
}

/// The generator of case `case` of run `seed` (splitmix64 of both: neighbouring cases differ).
pub fn case_rng(seed: u64, case: u64) -> ChaCha8Rng {
    let mut z = seed ^ case.wrapping_mul(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    ChaCha8Rng::seed_from_u64(z ^ (z >> 31))
}

/// The bytes of case `case`: the seeds themselves first, then mutants of a random seed.
pub fn case_bytes(t: &Target, seed: u64, case: u64) -> Vec<u8> {
    if (case as usize) < t.seeds.len() {
        return t.seeds[case as usize].clone();
    }
    let mut rng = case_rng(seed, case);
    let base = &t.seeds[rng.random_range(0..t.seeds.len())];
    let mut b = (t.mutate)(&mut rng, base, &t.seeds);
    // Now and then a second round: mutants of mutants reach further.
    if rng.random_bool(0.25) {
        b = (t.mutate)(&mut rng, &b, &t.seeds);
    }
    b
}

/// Printable preview of a case (escaped, at most `max` bytes).
pub fn preview(b: &[u8], max: usize) -> String {
    let s: String = b[..b.len().min(max)].escape_ascii().to_string();
    if b.len() > max {
        format!("{s}... ({} bytes in all)", b.len())
    } else {
        s
    }
}

/// One failure, as the child reports it to the parent.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct Failure {
    /// `panic`, `wrong`, `hang`, `memory`, `crash`, `seed-rejected`.
    pub kind: String,
    pub case: u64,
    pub seed: u64,
    pub message: String,
    pub reproducer: String,
    pub len: usize,
    pub preview: String,
}

impl Failure {
    /// What makes two failures the same (kind and the message's first line, numbers masked).
    fn key(&self) -> String {
        let first = self.message.lines().next().unwrap_or("");
        // Numbers masked (a run of digits, dots and exponents is one `#`).
        let mut masked = String::new();
        for c in first.chars().take(200) {
            let c = if c.is_ascii_digit() { '#' } else { c };
            if !(masked.ends_with('#') && (c == '#' || c == '.' || c == 'e')) {
                masked.push(c);
            }
        }
        format!("{}: {masked}", self.kind)
    }
}

/// Figures of a child's run.
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct Stats {
    pub cases: u64,
    pub accepted: u64,
    pub rejected: u64,
    pub max_peak_bytes: usize,
    pub max_peak_case: u64,
    pub max_case_ms: f64,
    pub slowest_case: u64,
    /// The first case not run.
    pub next_case: u64,
    /// The child ran to its budget (false: it stopped itself on a hang or the memory cap).
    pub finished: bool,
}

impl Stats {
    fn merge(&mut self, o: &Stats) {
        self.cases += o.cases;
        self.accepted += o.accepted;
        self.rejected += o.rejected;
        if o.max_peak_bytes > self.max_peak_bytes {
            self.max_peak_bytes = o.max_peak_bytes;
            self.max_peak_case = o.max_peak_case;
        }
        if o.max_case_ms > self.max_case_ms {
            self.max_case_ms = o.max_case_ms;
            self.slowest_case = o.slowest_case;
        }
    }
}

fn write_reproducer(target: &str, seed: u64, case: u64, bytes: &[u8]) -> PathBuf {
    let name = match std::env::var_os("LDM_FUZZ_REPLAY") {
        // Replaying a file: it is its own reproducer; do not pass it off as case 0 of a run.
        Some(p) => return PathBuf::from(p),
        None => format!("fail-{seed:x}-{case}.bin"),
    };
    let p = work_dir(target).join(name);
    std::fs::write(&p, bytes).unwrap_or_else(|e| panic!("write reproducer {}: {e}", p.display()));
    p
}

fn failure(t: &str, kind: &str, seed: u64, case: u64, bytes: &[u8], message: String) -> Failure {
    let path = write_reproducer(t, seed, case, bytes);
    Failure {
        kind: kind.into(),
        case,
        seed,
        message,
        reproducer: path.display().to_string(),
        len: bytes.len(),
        preview: preview(bytes, 200),
    }
}

/// Runs the target `name` (the calling `#[test]`'s name): in the parent, supervises children
/// and fails the test listing every distinct failure; in the child, runs the cases.
pub fn run(name: &'static str, build: impl FnOnce() -> Target) {
    if std::env::var(CHILD_ENV).as_deref() == Ok(name) {
        let t = build();
        assert_eq!(t.name, name, "target built for the wrong test");
        child_main(t);
    } else {
        parent_main(name);
    }
}

// ---------------------------------------------------------------- parent

fn parent_main(name: &str) {
    let seed = seed();
    let seconds = env_f64("LDM_FUZZ_SECONDS").unwrap_or(20.0);
    let cases = env_u64("LDM_FUZZ_CASES");
    let deadline = Instant::now() + Duration::from_secs_f64(seconds);
    let mut start = 0u64;
    let mut stats = Stats::default();
    let mut failures: BTreeMap<String, (Failure, usize)> = BTreeMap::new();
    let mut children = 0;
    let in_flight = work_dir(name).join("in-flight.bin");
    loop {
        children += 1;
        let left = deadline.saturating_duration_since(Instant::now()).as_secs_f64().max(1.0);
        let _ = std::fs::remove_file(&in_flight);
        let exe = std::env::current_exe().expect("current_exe");
        let mut cmd = Command::new(exe);
        cmd.args(["--exact", name, "--nocapture", "--test-threads=1"])
            .env(CHILD_ENV, name)
            .env(START_ENV, start.to_string())
            .env(DEADLINE_ENV, left.to_string())
            .env("LDM_FUZZ_SEED", seed.to_string())
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped());
        if let Some(c) = cases {
            cmd.env(END_ENV, c.to_string());
        }
        let mut child = cmd.spawn().expect("start the fuzz child");
        let err = child.stderr.take().unwrap();
        let err_thread = std::thread::spawn(move || {
            let mut s = String::new();
            let _ = BufReader::new(err).read_to_string(&mut s);
            s
        });
        // The child bounds itself (case timeout, deadline); this bounds the child.
        let hard = Instant::now() + Duration::from_secs_f64(left) + case_timeout() * 3 + Duration::from_secs(120);
        let out = child.stdout.take().unwrap();
        let (tx, rx) = mpsc::channel();
        std::thread::spawn(move || {
            for l in BufReader::new(out).lines().map_while(Result::ok) {
                let _ = tx.send(l);
            }
        });
        let mut child_stats: Option<Stats> = None;
        let status = loop {
            match rx.recv_timeout(Duration::from_millis(100)) {
                Ok(l) => {
                    // libtest writes "test NAME ... " without a newline before the test's output.
                    let marker = |m: &str| l.find(m).map(|i| l[i + m.len()..].to_string());
                    if let Some(j) = marker(FAIL_LINE) {
                        let f: Failure = serde_json::from_str(&j).expect("a failure line of the child");
                        record(&mut failures, f);
                    } else if let Some(j) = marker(STATS_LINE) {
                        child_stats = Some(serde_json::from_str(&j).expect("a stats line of the child"));
                    } else if !l.starts_with("test ")
                        && !l.starts_with("running ")
                        && !l.is_empty()
                        && !l.starts_with("test result")
                    {
                        println!("[{name}] {l}");
                    }
                }
                Err(mpsc::RecvTimeoutError::Timeout) => {}
                Err(mpsc::RecvTimeoutError::Disconnected) => break child.wait().expect("wait for the fuzz child"),
            }
            if Instant::now() > hard {
                let _ = child.kill();
                break child.wait().expect("wait for the killed fuzz child");
            }
        };
        let stderr = err_thread.join().unwrap_or_default();
        let finished = child_stats.as_ref().is_some_and(|s| s.finished);
        if let Some(s) = &child_stats {
            stats.merge(s);
            start = s.next_case;
        }
        if in_flight.exists() {
            // Died on a case (a signal: stack overflow, abort): the in-flight file holds it.
            let case = read_in_flight_case(name).unwrap_or(start);
            let bytes = std::fs::read(&in_flight).unwrap_or_default();
            let tail: Vec<&str> = stderr.lines().rev().take(6).collect::<Vec<_>>().into_iter().rev().collect();
            let f = failure(
                name,
                "crash",
                seed,
                case,
                &bytes,
                format!("the process died ({status}) on this case: {}", tail.join(" | ")),
            );
            record(&mut failures, f);
            stats.cases += 1;
            start = case + 1;
        } else if child_stats.is_none() {
            panic!("fuzz target {name}: the child ended ({status}) without a report or an in-flight case\nstderr:\n{stderr}");
        }
        let done_cases = cases.is_some_and(|c| start >= c);
        if done_cases
            || Instant::now() >= deadline
            || finished
            || failures.len() >= MAX_DISTINCT_FAILURES
            || children >= MAX_CHILDREN
        {
            break;
        }
    }
    println!(
        "fuzz target {name}: seed {seed:#x}, {} cases ({} accepted, {} rejected) in {children} process(es); largest peak memory of a \
         case {:.1} MiB (case {}), slowest case {:.1} ms (case {})",
        stats.cases,
        stats.accepted,
        stats.rejected,
        stats.max_peak_bytes as f64 / (1 << 20) as f64,
        stats.max_peak_case,
        stats.max_case_ms,
        stats.slowest_case
    );
    if !failures.is_empty() {
        let mut report = format!("fuzz target {name}: {} distinct failure(s) (seed {seed:#x}):\n", failures.len());
        for (key, (f, count)) in &failures {
            report.push_str(&format!(
                "- {key}\n  {count} case(s); first: case {} ({} bytes), reproducer {}\n  rerun: LDM_FUZZ_REPLAY={} cargo test --profile test --test fuzz_inputs {name}\n  message: {}\n  input: {}\n",
                f.case, f.len, f.reproducer, f.reproducer, f.message.replace('\n', "\n    "), f.preview
            ));
        }
        panic!("{report}");
    }
    assert!(stats.cases > 0, "fuzz target {name} ran no case");
}

fn record(failures: &mut BTreeMap<String, (Failure, usize)>, f: Failure) {
    println!("FAILURE {}: case {} ({} bytes) -> {}", f.kind, f.case, f.len, f.reproducer);
    failures.entry(f.key()).and_modify(|(_, n)| *n += 1).or_insert((f, 1));
}

fn read_in_flight_case(name: &str) -> Option<u64> {
    std::fs::read_to_string(work_dir(name).join("in-flight.txt")).ok()?.trim().parse().ok()
}

// ---------------------------------------------------------------- child

thread_local! {
    /// The message of the last panic on this thread (the hook keeps it, the worker reads it).
    static PANIC_MESSAGE: RefCell<Option<String>> = const { RefCell::new(None) };
}

fn install_panic_hook() {
    let default = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        if std::thread::current().name() == Some("fuzz-worker") {
            let msg = info
                .payload()
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| info.payload().downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "(non-string panic payload)".into());
            let loc = info.location().map(|l| format!("{}:{}", l.file(), l.line())).unwrap_or_default();
            PANIC_MESSAGE.with(|m| *m.borrow_mut() = Some(format!("panicked at {loc}: {msg}")));
        } else {
            default(info);
        }
    }));
}

type Job = (u64, Vec<u8>);
type Done = (u64, Result<Outcome, String>, Duration);

fn spawn_worker(check: Arc<CheckFn>) -> (mpsc::Sender<Job>, mpsc::Receiver<Done>) {
    let (job_tx, job_rx) = mpsc::channel::<Job>();
    let (done_tx, done_rx) = mpsc::channel::<Done>();
    std::thread::Builder::new()
        .name("fuzz-worker".into())
        .stack_size(8 << 20)
        .spawn(move || {
            alloc::mark_worker();
            for (case, bytes) in job_rx {
                let t0 = Instant::now();
                let r = std::panic::catch_unwind(AssertUnwindSafe(|| check(&bytes)))
                    .map_err(|_| PANIC_MESSAGE.with(|m| m.borrow_mut().take()).unwrap_or_else(|| "panicked".into()));
                let el = t0.elapsed();
                drop(bytes);
                if done_tx.send((case, r, el)).is_err() {
                    break;
                }
            }
        })
        .expect("spawn the fuzz worker");
    (job_tx, done_rx)
}

fn emit_failure(f: &Failure) {
    println!("{FAIL_LINE}{}", serde_json::to_string(f).expect("failure as JSON"));
}

fn child_main(t: Target) {
    install_panic_hook();
    let seed = seed();
    let start = env_u64(START_ENV).unwrap_or(0);
    let replay = std::env::var_os("LDM_FUZZ_REPLAY").map(PathBuf::from);
    let end = if replay.is_some() { start + 1 } else { env_u64(END_ENV).unwrap_or(u64::MAX) };
    let end = if std::env::var_os("LDM_FUZZ_SECONDS").is_none() && env_u64(END_ENV).is_none() && replay.is_none() {
        t.default_cases.max(t.seeds.len() as u64)
    } else {
        end
    };
    let deadline = Instant::now() + Duration::from_secs_f64(env_f64(DEADLINE_ENV).unwrap_or(20.0));
    let timeout = case_timeout();
    let cap = memory_cap();
    let dir = work_dir(t.name);
    let (jobs, done) = spawn_worker(t.check.clone());
    let mut stats = Stats { next_case: start, ..Default::default() };
    let mut case = start;
    let mut next_progress = Instant::now();
    while case < end && (Instant::now() < deadline || case < t.seeds.len() as u64) {
        let bytes = match &replay {
            Some(p) => std::fs::read(p).unwrap_or_else(|e| panic!("LDM_FUZZ_REPLAY {}: {e}", p.display())),
            None => case_bytes(&t, seed, case),
        };
        std::fs::write(dir.join("in-flight.txt"), case.to_string()).expect("write in-flight.txt");
        std::fs::write(dir.join("in-flight.bin"), &bytes).expect("write in-flight.bin");
        let job = (case, bytes.clone());
        let base = alloc::arm(cap);
        jobs.send(job).expect("the fuzz worker takes a case");
        let t0 = Instant::now();
        let result = loop {
            match done.recv_timeout(Duration::from_millis(5)) {
                Ok(d) => break Some(d),
                Err(mpsc::RecvTimeoutError::Timeout) => {}
                Err(mpsc::RecvTimeoutError::Disconnected) => break None,
            }
            if let Some(req) = alloc::over_cap() {
                let msg = format!(
                    "memory: an allocation of {req} bytes would take the case above the cap of {} MiB (peak so far {:.1} MiB above \
                     the baseline) after {:.1} s",
                    cap >> 20,
                    (alloc::peak() - base) as f64 / (1 << 20) as f64,
                    t0.elapsed().as_secs_f64()
                );
                stop_child(&t, seed, case, &bytes, "memory", msg, &stats);
            }
            if alloc::in_use().saturating_sub(base) > cap {
                let msg = format!(
                    "memory: the bytes in use grew more than {} MiB above the baseline during the case",
                    cap >> 20
                );
                stop_child(&t, seed, case, &bytes, "memory", msg, &stats);
            }
            if t0.elapsed() > timeout {
                let msg = format!(
                    "hang: still running after {:.0} s (LDM_FUZZ_CASE_TIMEOUT); memory peak {:.1} MiB above the baseline",
                    timeout.as_secs_f64(),
                    (alloc::peak() - base) as f64 / (1 << 20) as f64
                );
                stop_child(&t, seed, case, &bytes, "hang", msg, &stats);
            }
        };
        let peak = alloc::disarm().saturating_sub(base);
        let Some((done_case, r, el)) = result else { panic!("the fuzz worker ended") };
        assert_eq!(done_case, case);
        stats.cases += 1;
        if peak > stats.max_peak_bytes {
            stats.max_peak_bytes = peak;
            stats.max_peak_case = case;
        }
        let ms = el.as_secs_f64() * 1e3;
        if ms > stats.max_case_ms {
            stats.max_case_ms = ms;
            stats.slowest_case = case;
        }
        let is_seed = (case as usize) < t.seeds.len() && replay.is_none();
        match r {
            Ok(Outcome::Accepted) => stats.accepted += 1,
            Ok(Outcome::Rejected(msg)) => {
                stats.rejected += 1;
                if is_seed {
                    emit_failure(&failure(
                        t.name,
                        "seed-rejected",
                        seed,
                        case,
                        &bytes,
                        format!("a valid seed was refused: {msg}"),
                    ));
                } else if msg.trim().is_empty() {
                    emit_failure(&failure(
                        t.name,
                        "wrong",
                        seed,
                        case,
                        &bytes,
                        "refused with an empty error message".into(),
                    ));
                }
            }
            Ok(Outcome::Wrong(msg)) => emit_failure(&failure(t.name, "wrong", seed, case, &bytes, msg)),
            Err(msg) => emit_failure(&failure(t.name, "panic", seed, case, &bytes, msg)),
        }
        case += 1;
        stats.next_case = case;
        if Instant::now() >= next_progress {
            // The parent keeps the last of these: what a crash on a later case must not lose.
            next_progress = Instant::now() + Duration::from_secs(1);
            println!("{STATS_LINE}{}", serde_json::to_string(&stats).expect("stats as JSON"));
        }
    }
    let _ = std::fs::remove_file(dir.join("in-flight.bin"));
    let _ = std::fs::remove_file(dir.join("in-flight.txt"));
    stats.finished = true;
    println!("{STATS_LINE}{}", serde_json::to_string(&stats).expect("stats as JSON"));
}

/// Reports a case the worker cannot come back from, with the stats so far, and ends the child
/// (the parent starts a new one at the next case).
fn stop_child(t: &Target, seed: u64, case: u64, bytes: &[u8], kind: &str, msg: String, stats: &Stats) -> ! {
    emit_failure(&failure(t.name, kind, seed, case, bytes, msg));
    if let Some(s) = env_f64("LDM_FUZZ_HOLD_SECONDS") {
        // For a debugger: the worker stays where it hung or parked (e.g. `gdb -p PID`).
        eprintln!("fuzz: holding the stopped case for {s} s (LDM_FUZZ_HOLD_SECONDS), pid {}", std::process::id());
        std::thread::sleep(Duration::from_secs_f64(s));
    }
    let _ = std::fs::remove_file(work_dir(t.name).join("in-flight.bin"));
    let _ = std::fs::remove_file(work_dir(t.name).join("in-flight.txt"));
    let mut s = stats.clone();
    s.cases += 1;
    s.next_case = case + 1;
    s.finished = false;
    println!("{STATS_LINE}{}", serde_json::to_string(&s).expect("stats as JSON"));
    use std::io::Write;
    let _ = std::io::stdout().flush();
    std::process::exit(3);
}
