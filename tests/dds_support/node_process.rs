//! The `link_distance node` binary as a child process: start, read its lines, signal, stop.

use super::*;

/// The node binary, started with `args`, stdout and stderr collected line by line.
pub struct NodeProcess {
    pub(crate) child: Child,
    pub(crate) stdout: Receiver<String>,
    pub(crate) stdout_lines: Vec<String>,
    pub(crate) stderr: Arc<Mutex<Vec<String>>>,
    pub(crate) exited: Option<ExitStatus>,
}

impl NodeProcess {
    /// Starts `link_distance` with `args` (e.g. `["node", "--ros-args", "-p", ...]`) in the repo
    /// root, inheriting the isolated environment.
    pub fn spawn(args: &[&str]) -> NodeProcess {
        Self::spawn_with_env(args, &[])
    }

    /// As [`NodeProcess::spawn`], with extra environment variables.
    pub fn spawn_with_env(args: &[&str], envs: &[(&str, &str)]) -> NodeProcess {
        assert_isolated("the node");
        let mut child = Command::new(env!("CARGO_BIN_EXE_link_distance"))
            .args(args)
            .envs(envs.iter().copied())
            .current_dir(repo())
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("start the link_distance binary");
        let (tx, stdout) = mpsc::channel();
        let out = child.stdout.take().unwrap();
        std::thread::spawn(move || {
            for line in BufReader::new(out).lines().map_while(Result::ok) {
                if tx.send(line).is_err() {
                    break;
                }
            }
        });
        let stderr = Arc::new(Mutex::new(Vec::new()));
        let sink = stderr.clone();
        let err = child.stderr.take().unwrap();
        std::thread::spawn(move || {
            for line in BufReader::new(err).lines().map_while(Result::ok) {
                sink.lock().unwrap().push(line);
            }
        });
        NodeProcess { child, stdout, stdout_lines: Vec::new(), stderr, exited: None }
    }

    pub fn pid(&self) -> u32 {
        self.child.id()
    }

    /// Everything the node printed on stderr so far.
    pub fn stderr(&self) -> String {
        self.stderr.lock().unwrap().join("\n")
    }

    /// Everything the node printed on stdout so far.
    pub fn stdout(&mut self) -> String {
        self.stdout_lines.extend(self.stdout.try_iter());
        self.stdout_lines.join("\n")
    }

    /// True while the process runs.
    pub fn is_running(&mut self) -> bool {
        if self.exited.is_none() {
            self.exited = self.child.try_wait().expect("try_wait on the node");
        }
        self.exited.is_none()
    }

    /// Panics (with the node's output) unless it is still running.
    pub fn assert_running(&mut self, when: &str) {
        if !self.is_running() {
            let (out, err) = (self.stdout(), self.stderr());
            panic!("the node exited {when} ({:?})\nstdout:\n{out}\nstderr:\n{err}", self.exited);
        }
    }

    /// Waits for the first stdout line starting with `prefix`; panics (with stderr) on timeout
    /// or if the node exits first.
    pub fn wait_line(&mut self, prefix: &str, timeout: Duration) -> String {
        let deadline = Instant::now() + timeout;
        loop {
            if let Some(l) = self.stdout_lines.iter().find(|l| l.starts_with(prefix)) {
                return l.clone();
            }
            let left = deadline.saturating_duration_since(Instant::now());
            match self.stdout.recv_timeout(left.min(Duration::from_millis(100))) {
                Ok(line) => self.stdout_lines.push(line),
                Err(RecvTimeoutError::Timeout) => {}
                Err(RecvTimeoutError::Disconnected) => {
                    let _ = self.child.wait().map(|s| self.exited = Some(s));
                    panic!(
                        "the node closed stdout ({:?}) before printing a line starting with {prefix:?}\nstdout:\n{}\nstderr:\n{}",
                        self.exited,
                        self.stdout_lines.join("\n"),
                        self.stderr()
                    );
                }
            }
            if Instant::now() > deadline {
                panic!(
                    "timeout ({timeout:?}) waiting for the node's line starting with {prefix:?}\nstdout:\n{}\nstderr:\n{}",
                    self.stdout_lines.join("\n"),
                    self.stderr()
                );
            }
        }
    }

    /// Waits for the ready line.
    pub fn wait_ready(&mut self, timeout: Duration) -> String {
        self.wait_line(READY_PREFIX, timeout)
    }

    /// Sends SIGINT and checks that the node exits 0 within `timeout`, printing the stopped line.
    pub fn interrupt_and_check_exit(&mut self, timeout: Duration) {
        self.assert_running("before SIGINT");
        // The process we started (its pid is still ours: not yet reaped).
        assert!(send_signal("INT", &self.child.id().to_string()), "sending SIGINT to the node failed");
        let status = wait_for(timeout, "the node to exit after SIGINT", || self.child.try_wait().expect("try_wait"));
        self.exited = Some(status);
        // stdout closes at exit: read the rest.
        let rest_deadline = Instant::now() + Duration::from_secs(5);
        while let Ok(line) = self.stdout.recv_timeout(rest_deadline.saturating_duration_since(Instant::now())) {
            self.stdout_lines.push(line);
        }
        assert!(
            status.success(),
            "the node exited with {status} after SIGINT (expected 0)\nstdout:\n{}\nstderr:\n{}",
            self.stdout_lines.join("\n"),
            self.stderr()
        );
        assert!(
            self.stdout_lines.iter().any(|l| l.starts_with(STOPPED_PREFIX)),
            "the node exited 0 but printed no line starting with {STOPPED_PREFIX:?}\nstdout:\n{}",
            self.stdout_lines.join("\n")
        );
    }
}

impl Drop for NodeProcess {
    fn drop(&mut self) {
        if self.exited.is_none() && matches!(self.child.try_wait(), Ok(None)) {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}
