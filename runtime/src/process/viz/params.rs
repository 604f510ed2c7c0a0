//! The live view's parameters: a Foxglove Parameters panel reads the run's live parameters
//! (`furrow_control::params`) and sets them. A set is validated as the config is
//! (`params::apply` on the run's config as changed so far: the law built again, the section
//! checked, a refusal worded as loading the file with that `--set` words it) and then handed
//! to the view's loop, which sends it to the controller on `/params/set`; the controller
//! applies it at its next period and logs it on `/params`. The answer to a set is the value
//! accepted (the controller cannot refuse what passed the config's checks); the clients that
//! subscribed to updates get it again once the controller applied it, and the log says when.
//!
//! The view takes at most [`SETS_PER_S`] parameter sets a second; more are refused, each with
//! an error status to its client, and counted.

use std::path::PathBuf;
use std::sync::mpsc::Sender;
use std::sync::Mutex;
use std::time::{Duration, Instant};

use foxglove::websocket::{
    AnyClient, GetParametersResponder, Parameter, ParameterHandler, ParameterValue,
    SetParametersResponder,
};
use furrow_control::config::Config;
use furrow_control::{params, Scenario};

/// Parameter sets a second the view takes, from all clients together.
pub const SETS_PER_S: u32 = 50;

/// What the handler did, for `live.json`.
#[derive(Debug, Default, Clone, Copy, serde::Serialize)]
pub struct ParamCounts {
    pub accepted: u64,
    /// Refused by the config's validation, or not a live parameter, or not a number.
    pub refused: u64,
    /// Refused for coming faster than [`SETS_PER_S`].
    pub rate_limited: u64,
}

struct State {
    /// The run's config with every accepted change.
    cfg: Config,
    /// Each live parameter's current value.
    values: Vec<(&'static str, f64)>,
    window: Instant,
    in_window: u32,
    counts: ParamCounts,
}

/// The view's [`ParameterHandler`].
pub struct LiveParams {
    config: PathBuf,
    state: Mutex<State>,
    /// To the view's loop: (parameter, value, when it was asked for) to send to the
    /// controller.
    to_loop: Mutex<Sender<(u32, f64, u64)>>,
}

impl LiveParams {
    /// The parameters of `scenario` (loaded from `config`); accepted changes go to
    /// `to_loop`.
    pub fn new(config: PathBuf, scenario: &Scenario, to_loop: Sender<(u32, f64, u64)>) -> Self {
        LiveParams {
            config,
            state: Mutex::new(State {
                cfg: scenario.config.clone(),
                values: params::of(&scenario.config),
                window: Instant::now(),
                in_window: 0,
                counts: ParamCounts::default(),
            }),
            to_loop: Mutex::new(to_loop),
        }
    }

    /// A change the controller applied (`/params`), whoever asked for it: the values reported
    /// and the config later sets are checked against are the run's own, `[[params]]` ones
    /// included.
    pub fn applied(&self, name: &'static str, value: f64) {
        if let Ok(mut st) = self.state.lock() {
            // Passed the config's checks once already; a refusal now would change nothing.
            if params::apply(&mut st.cfg, name, value).is_ok() {
                if let Some(v) = st.values.iter_mut().find(|(n, _)| *n == name) {
                    v.1 = value;
                }
            }
        }
    }

    /// What was accepted and refused so far.
    pub fn counts(&self) -> ParamCounts {
        self.state.lock().map(|s| s.counts).unwrap_or_default()
    }

    /// One parameter set: `Ok` with the value taken, or the message the client gets.
    fn set_one(&self, st: &mut State, p: &Parameter) -> Result<f64, String> {
        let now = Instant::now();
        if now.duration_since(st.window) >= Duration::from_secs(1) {
            st.window = now;
            st.in_window = 0;
        }
        if st.in_window >= SETS_PER_S {
            st.counts.rate_limited += 1;
            return Err(format!(
                "{}: not changed, too many parameter sets (at most {SETS_PER_S} a second)",
                p.name
            ));
        }
        st.in_window += 1;
        let refuse = |st: &mut State, why: String| {
            st.counts.refused += 1;
            Err(why)
        };
        let Some(&(name, _)) = st.values.iter().find(|(n, _)| *n == p.name) else {
            let names: Vec<&str> = st.values.iter().map(|(n, _)| *n).collect();
            return refuse(
                st,
                format!(
                    "{} is not a live parameter of this run; the live parameters are {}",
                    p.name,
                    names.join(", ")
                ),
            );
        };
        let value = match &p.value {
            Some(ParameterValue::Float64(v)) => *v,
            Some(ParameterValue::Integer(v)) => *v as f64,
            _ => return refuse(st, format!("{name} must be a number")),
        };
        let mut cfg = st.cfg.clone();
        if let Err(e) = params::apply(&mut cfg, name, value) {
            return refuse(st, format!("{}: {e}", self.config.display()));
        }
        let Some(id) = params::id(name) else {
            return refuse(st, format!("{name} has no parameter number"));
        };
        let sent = self
            .to_loop
            .lock()
            .map(|tx| tx.send((id, value, crate::clock::realtime_ns())).is_ok());
        if !matches!(sent, Ok(true)) {
            return refuse(st, format!("{name}: the live view is stopping"));
        }
        st.cfg = cfg;
        if let Some(v) = st.values.iter_mut().find(|(n, _)| *n == name) {
            v.1 = value;
        }
        st.counts.accepted += 1;
        Ok(value)
    }
}

impl ParameterHandler for LiveParams {
    fn get(
        &self,
        _client: AnyClient,
        names: Vec<String>,
        _request_id: Option<String>,
        responder: GetParametersResponder,
    ) {
        let values = self
            .state
            .lock()
            .map(|s| s.values.clone())
            .unwrap_or_default();
        responder.respond(
            values
                .into_iter()
                .filter(|(n, _)| names.is_empty() || names.iter().any(|m| m == n))
                .map(|(n, v)| Parameter::float64(n, v))
                .collect(),
        );
    }

    fn set(
        &self,
        client: AnyClient,
        parameters: Vec<Parameter>,
        _request_id: Option<String>,
        responder: SetParametersResponder,
    ) {
        let Ok(mut st) = self.state.lock() else {
            client.send_error("the live view's parameters are unavailable");
            responder.respond(Vec::new());
            return;
        };
        let mut now = Vec::new();
        for p in &parameters {
            match self.set_one(&mut st, p) {
                Ok(v) => now.push(Parameter::float64(p.name.clone(), v)),
                Err(why) => {
                    client.send_error(why);
                    // The client is told the value that stands.
                    if let Some(&(n, v)) = st.values.iter().find(|(n, _)| *n == p.name) {
                        now.push(Parameter::float64(n, v));
                    }
                }
            }
        }
        responder.respond(now);
    }
}
