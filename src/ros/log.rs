//! The node's logger: the console (stderr, in the rcutils format) and `/rosout`, with per-key
//! throttling for what a peer can make happen at any rate.

use std::collections::HashMap;
use std::time::{Duration, Instant};

use ros2_client::log::LogLevel;
use ros2_client::rosout::RosoutRaw;
use ros2_client::Node;

/// Console + `/rosout` logger with per-key throttling (a 10 kHz stream of bad transforms gives
/// one line per interval, with the count).
pub struct Logger {
    name: String,
    level: LogLevel,
    throttled: HashMap<String, (Instant, u64)>,
}

impl Logger {
    pub const THROTTLE: Duration = Duration::from_secs(5);

    pub fn new(name: &str, level: LogLevel) -> Self {
        Logger { name: name.to_string(), level, throttled: HashMap::new() }
    }

    pub fn log(&self, node: Option<&Node>, level: LogLevel, msg: &str) {
        if (level as u8) < (self.level as u8) {
            return;
        }
        let tag = match level {
            LogLevel::Debug => "DEBUG",
            LogLevel::Info => "INFO",
            LogLevel::Warn => "WARN",
            LogLevel::Error => "ERROR",
            LogLevel::Fatal => "FATAL",
        };
        let now = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).unwrap_or_default();
        eprintln!("[{tag}] [{}.{:09}] [{}]: {msg}", now.as_secs(), now.subsec_nanos(), self.name);
        if let Some(node) = node {
            node.rosout_raw(
                ros2_client::builtin_interfaces::Time::now(),
                level,
                &self.name,
                msg,
                file!(),
                "node",
                line!(),
            );
        }
    }

    /// Logs `msg` under `key` at most once per [`Self::THROTTLE`], with the count of the
    /// suppressed repeats.
    pub fn log_throttled(&mut self, node: Option<&Node>, level: LogLevel, key: &str, msg: &str) {
        let now = Instant::now();
        let entry = self.throttled.entry(key.to_string()).or_insert((now - Self::THROTTLE * 2, 0));
        if now.duration_since(entry.0) >= Self::THROTTLE {
            let suppressed = entry.1;
            *entry = (now, 0);
            let text = if suppressed > 0 {
                format!("{msg} ({suppressed} more like this since the last report)")
            } else {
                msg.to_string()
            };
            self.log(node, level, &text);
        } else {
            entry.1 += 1;
        }
    }
}
