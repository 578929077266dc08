//! The parameters that can change while the node runs (`ros2 param set`): the validator that
//! accepts or refuses a change, the values the event loop sees, and the timers they set.

use std::sync::mpsc::Receiver;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use ros2_client::{NodeOptions, ParameterValue};
use tokio::time::{interval, Interval, MissedTickBehavior};

use super::NodeConfig;
use crate::pipeline::Monitor;
use crate::ros::params::{NodeParams, ParamValue};

/// The node's options, with parameter services whose changes are validated against the node's
/// parameter model (read-only ones, types, ranges) and then sent to the receiver returned, for
/// the event loop to apply the ones that can change live.
pub(super) fn node_options(cfg: &NodeConfig) -> (NodeOptions, Receiver<(String, ParameterValue)>) {
    let model = Arc::new(Mutex::new(cfg.params.clone()));
    let (param_tx, param_rx) = std::sync::mpsc::channel::<(String, ParameterValue)>();
    let initial = cfg.declared_parameters.clone();
    let param_tx = Mutex::new(param_tx);
    let mut options = NodeOptions::new()
        .enable_rosout(true)
        .start_parameter_services(true)
        .parameter_validator(Box::new(move |name: &str, value: &ParameterValue| -> Result<(), String> {
            if initial.iter().any(|(n, v)| n == name && v == value) {
                return Ok(()); // the declaration of its start value
            }
            let v = ParamValue::try_from(value).map_err(|e| e.to_string())?;
            let mut m = model.lock().map_err(|_| "parameter model poisoned".to_string())?;
            let mut next = m.clone();
            next.set(name, v).map_err(|e| e.to_string())?;
            *m = next;
            Ok(())
        }))
        .parameter_set_action(Box::new(move |name: &str, value: &ParameterValue| -> Result<(), String> {
            if let Ok(tx) = param_tx.lock() {
                let _ = tx.send((name.to_string(), value.clone()));
            }
            Ok(())
        }));
    for (n, v) in &cfg.declared_parameters {
        options = options.declare_parameter(n, v.clone());
    }
    (options, param_rx)
}

/// The values that can change while the node runs, as the event loop sees them.
pub(super) struct Live {
    pub params: NodeParams,
}

/// What a parameter change needs besides the new value.
pub(super) enum Retime {
    Publish,
    Watchdog,
    Diagnostics,
    Hulls,
}

fn period(rate_hz: f64) -> Duration {
    if rate_hz > 0.0 {
        Duration::from_secs_f64(1.0 / rate_hz)
    } else {
        Duration::from_secs(3600)
    }
}

impl Live {
    pub fn new(cfg: &NodeConfig) -> Self {
        Live { params: cfg.params.clone() }
    }
    fn publish_period(&self) -> Duration {
        period(self.params.publish_rate)
    }
    fn diagnostics_period(&self) -> Duration {
        period(self.params.diagnostics_rate)
    }
    fn watchdog_period(&self) -> Duration {
        if self.params.max_pose_age > 0.0 {
            Duration::from_secs_f64((self.params.max_pose_age / 4.0).max(0.01))
        } else {
            Duration::from_secs(3600)
        }
    }
    /// `Some(max distance)` of the witness markers when they are published.
    pub fn markers(&self) -> Option<f64> {
        self.params.publish_markers.then_some(self.params.marker_max_distance)
    }

    /// Applies one change the parameter validator accepted (so `set` accepts it too;
    /// read-only parameters never get here), and says what else it needs.
    pub fn apply(&mut self, name: &str, v: &ParamValue, monitor: &mut Monitor) -> Option<Retime> {
        self.params.set(name, v.clone()).ok()?;
        match name {
            "publish_rate" => Some(Retime::Publish),
            "max_pose_age" => {
                monitor.set_max_pose_age(self.params.max_pose_age);
                Some(Retime::Watchdog)
            }
            "max_future_stamp" => {
                monitor.set_max_future_stamp(self.params.max_future_stamp);
                None
            }
            "diagnostics_rate" => Some(Retime::Diagnostics),
            "marker_hulls" => Some(Retime::Hulls),
            "eps" | "max_descent_steps" | "max_swap_iterations" | "warm_start" => {
                monitor.set_query(self.params.query_params(), self.params.warm_start);
                None
            }
            _ => None,
        }
    }
}

/// The event loop's timers: publishing at `publish_rate` (when above 0), the stale-pose
/// watchdog, `/diagnostics`, and the status line.
pub(super) struct Timers {
    pub publish: Interval,
    pub watchdog: Interval,
    pub diagnostics: Interval,
    pub status: Interval,
}

/// A timer that skips the ticks it missed (a busy loop never bursts to catch up).
fn timer(period: Duration) -> Interval {
    let mut t = interval(period);
    t.set_missed_tick_behavior(MissedTickBehavior::Skip);
    t
}

impl Timers {
    pub fn new(live: &Live) -> Timers {
        Timers {
            publish: timer(live.publish_period()),
            watchdog: timer(live.watchdog_period()),
            diagnostics: timer(live.diagnostics_period()),
            status: timer(Duration::from_secs(1)),
        }
    }

    /// Restarts the timer a parameter change affects.
    pub fn retime(&mut self, r: &Retime, live: &Live) {
        match r {
            Retime::Publish => self.publish = interval(live.publish_period()),
            Retime::Watchdog => self.watchdog = interval(live.watchdog_period()),
            Retime::Diagnostics => self.diagnostics = interval(live.diagnostics_period()),
            Retime::Hulls => {}
        }
    }
}
