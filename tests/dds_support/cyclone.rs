//! The Cyclone DDS peer (Python, `tests/peers/`) as a child process speaking JSON lines.

use super::*;

/// The Python of the test suite: `LDM_PYTHON`, else `<repo>/.venv/bin/python`; panics (the
/// test fails, it is not skipped) when missing or without `cyclonedds`.
pub fn python() -> PathBuf {
    let py = std::env::var_os("LDM_PYTHON").map(PathBuf::from).unwrap_or_else(|| repo().join(".venv/bin/python"));
    assert!(
        py.exists(),
        "no Python at {} for the Cyclone DDS peer: run `bash scripts/setup-python.sh` (or set LDM_PYTHON)",
        py.display()
    );
    let out = Command::new(&py).args(["-c", "import cyclonedds.domain"]).output().expect("run python");
    assert!(
        out.status.success(),
        "{} cannot import cyclonedds: run `bash scripts/setup-python.sh`\n{}",
        py.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    py
}

/// The Cyclone DDS peer (`tests/peers/cyclone_peer.py`): commands as JSON lines on its stdin,
/// events as JSON lines from its stdout. Samples it reads are kept in [`CyclonePeer::samples`];
/// the other events are answered in order by [`CyclonePeer::expect`].
pub struct CyclonePeer {
    pub(crate) child: Child,
    pub(crate) stdin: Option<ChildStdin>,
    pub(crate) events_rx: Receiver<Value>,
    pub(crate) events: VecDeque<Value>,
    pub(crate) samples: Vec<Value>,
    pub(crate) stderr: Arc<Mutex<String>>,
}

impl CyclonePeer {
    /// Starts the peer with `args` (`--pub KIND=TOPIC`, `--sub KIND=TOPIC`, ...) and waits for
    /// its ready event.
    pub fn spawn(args: &[&str]) -> CyclonePeer {
        assert_isolated("the Cyclone DDS peer");
        let script = repo().join("tests/peers/cyclone_peer.py");
        let mut child = Command::new(python())
            .arg("-u")
            .arg(&script)
            .args(["--max-seconds", "300"])
            .args(args)
            .current_dir(repo().join("tests/peers"))
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("start the Cyclone DDS peer");
        let (tx, events_rx) = mpsc::channel();
        let out = child.stdout.take().unwrap();
        std::thread::spawn(move || {
            for line in BufReader::new(out).lines().map_while(Result::ok) {
                let v: Value = serde_json::from_str(&line)
                    .unwrap_or_else(|e| json!({"event": "unparsable", "line": line, "error": e.to_string()}));
                if tx.send(v).is_err() {
                    break;
                }
            }
        });
        let stderr = Arc::new(Mutex::new(String::new()));
        let sink = stderr.clone();
        let err = child.stderr.take().unwrap();
        std::thread::spawn(move || {
            let mut s = String::new();
            for line in BufReader::new(err).lines().map_while(Result::ok) {
                s.push_str(&line);
                s.push('\n');
                *sink.lock().unwrap() = s.clone();
            }
        });
        let stdin = child.stdin.take();
        let mut peer = CyclonePeer { child, stdin, events_rx, events: VecDeque::new(), samples: Vec::new(), stderr };
        peer.expect("ready", Duration::from_secs(30));
        peer
    }

    pub fn stderr(&self) -> String {
        self.stderr.lock().unwrap().clone()
    }

    pub(crate) fn route(&mut self, v: Value) {
        match v["event"].as_str() {
            Some("sample") => self.samples.push(v),
            Some("error") | Some("unparsable") => {
                panic!("Cyclone peer reported: {v}\npeer stderr:\n{}", self.stderr())
            }
            _ => self.events.push_back(v),
        }
    }

    /// Moves what the peer printed so far into the queues, waiting at most `wait`.
    pub fn pump(&mut self, wait: Duration) {
        match self.events_rx.recv_timeout(wait) {
            Ok(v) => self.route(v),
            Err(RecvTimeoutError::Timeout) => {}
            Err(RecvTimeoutError::Disconnected) => {
                let status = self.child.try_wait().ok().flatten();
                panic!("the Cyclone peer exited ({status:?})\npeer stderr:\n{}", self.stderr());
            }
        }
        while let Ok(v) = self.events_rx.try_recv() {
            self.route(v);
        }
    }

    /// Sends one command.
    pub fn send(&mut self, cmd: Value) {
        let stdin = self.stdin.as_mut().expect("peer stdin");
        writeln!(stdin, "{cmd}")
            .and_then(|_| stdin.flush())
            .unwrap_or_else(|e| panic!("cannot send {cmd} to the Cyclone peer: {e}\npeer stderr:\n{}", self.stderr()));
    }

    /// The next non-sample event; panics unless it is `event` (or on timeout).
    pub fn expect(&mut self, event: &str, timeout: Duration) -> Value {
        let deadline = Instant::now() + timeout;
        loop {
            if let Some(v) = self.events.pop_front() {
                assert_eq!(v["event"], event, "Cyclone peer: expected a {event:?} event, got {v}");
                return v;
            }
            if Instant::now() > deadline {
                panic!(
                    "timeout ({timeout:?}) waiting for the Cyclone peer's {event:?} event\npeer stderr:\n{}",
                    self.stderr()
                );
            }
            self.pump(Duration::from_millis(50));
        }
    }

    /// Waits until the peer's `direction` ("pub" or "sub") entity `entity` has `count` matches.
    pub fn wait_matched(&mut self, entity: &str, direction: &str, count: usize, timeout: Duration) {
        self.send(json!({"cmd": "wait_matched", "entity": entity, "direction": direction, "count": count, "timeout": timeout.as_secs_f64()}));
        self.expect("matched", timeout + Duration::from_secs(5));
    }

    /// Publishes `samples` on `entity`, `period` apart; returns each sample as sent.
    pub fn publish(&mut self, entity: &str, samples: Vec<Value>, period: Duration) -> Vec<Value> {
        let n = samples.len();
        self.send(json!({"cmd": "publish", "entity": entity, "samples": samples, "period": period.as_secs_f64()}));
        let bound = period * n as u32 + Duration::from_secs(10);
        (0..n).map(|_| self.expect("published", bound)["data"].clone()).collect()
    }

    /// Waits until every matched reader acknowledged what `entity` wrote.
    pub fn wait_acked(&mut self, entity: &str, timeout: Duration) {
        self.send(json!({"cmd": "wait_acked", "entity": entity, "timeout": timeout.as_secs_f64()}));
        self.expect("acked", timeout + Duration::from_secs(5));
    }

    /// Brings the peer's reader of `publisher`'s topic into sync before a test sends the samples
    /// it checks: publishes `probe` every 20 ms until the peer has read two probes (`is_probe`
    /// on a sample's `data`, whichever reader read it: give the peer one reader of the topic),
    /// then returns. Tests filter probes out of `samples()`.
    ///
    /// Why: a volatile Cyclone reader takes the first HEARTBEAT it gets from a non-Cyclone
    /// writer as the start of the stream and skips every sequence number up to that heartbeat's
    /// last one (`gap_end_seq = lastseq + 1` in Cyclone's `handle_Heartbeat`; its matching code
    /// says "the first samples written after matching the reader may be lost"). RustDDS ends
    /// each datagram of batched DATA with a heartbeat announcing everything written so far, so
    /// a burst written right after matching loses the samples that did not fit in the first
    /// datagram. That was a CI failure of `rust_tf_to_cyclone` (2 of 3 samples read);
    /// `rust_burst_to_cyclone_after_sync` shows the stream is reliable once in sync. The first
    /// probe read proves a heartbeat came with it (RustDDS puts one after every reliable DATA);
    /// the second, read from the same socket after it, proves that heartbeat was processed.
    pub fn sync_reader<M: serde::Serialize + Clone + std::fmt::Debug>(
        &mut self,
        publisher: &Publisher<M>,
        probe: &M,
        is_probe: impl Fn(&Value) -> bool,
        timeout: Duration,
    ) {
        let deadline = Instant::now() + timeout;
        let mut published = 0;
        loop {
            publisher.publish(probe.clone()).expect("publish a sync probe");
            published += 1;
            let next = Instant::now() + Duration::from_millis(20);
            while let Some(left) = next.checked_duration_since(Instant::now()) {
                self.pump(left);
            }
            let read = self.samples.iter().filter(|s| is_probe(&s["data"])).count();
            if read >= 2 {
                return;
            }
            if Instant::now() > deadline {
                panic!(
                    "timeout ({timeout:?}) bringing the Cyclone reader into sync: {read} of {published} probe(s) read\npeer stderr:\n{}",
                    self.stderr()
                );
            }
        }
    }

    /// Samples read so far (each `{"event": "sample", "entity", "topic", "data"}`).
    pub fn samples(&mut self) -> &[Value] {
        self.pump(Duration::ZERO);
        &self.samples
    }

    /// Waits until `done(samples so far)` holds; panics naming `what` on timeout.
    pub fn wait_samples(&mut self, timeout: Duration, what: &str, mut done: impl FnMut(&[Value]) -> bool) {
        let deadline = Instant::now() + timeout;
        loop {
            self.pump(Duration::from_millis(20));
            if done(&self.samples) {
                return;
            }
            if Instant::now() > deadline {
                panic!(
                    "timeout ({timeout:?}) waiting for {what}; {} sample(s) read\npeer stderr:\n{}",
                    self.samples.len(),
                    self.stderr()
                );
            }
        }
    }

    /// Asks the peer to quit and checks it exits 0.
    pub fn quit(mut self) {
        self.send(json!({"cmd": "quit"}));
        self.stdin.take();
        let status = wait_for(Duration::from_secs(10), "the Cyclone peer to exit after quit", || {
            self.child.try_wait().expect("try_wait")
        });
        let stderr = self.stderr();
        assert!(status.success(), "the Cyclone peer exited with {status}\npeer stderr:\n{stderr}");
    }
}

impl Drop for CyclonePeer {
    fn drop(&mut self) {
        if matches!(self.child.try_wait(), Ok(None)) {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}
