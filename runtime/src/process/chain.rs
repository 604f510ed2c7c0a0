//! The control nodes one process runs: estimator → reference → controller, any of them, called
//! in sequence on each input.
//!
//! One node alone is `furrow estimator|reference|controller`; several are `furrow composed`
//! (`[runtime] compose`). Each node keeps its own iceoryx2 node and `/status` and publishes
//! every channel it publishes alone, so the logger, the launcher and any other subscriber see
//! the same messages. What composing removes is the hand-off between the composed nodes: the
//! estimator's pose goes to the reference and the controller as a value, not through shared
//! memory and a wake-up of another process. A node whose input comes from a node in another
//! process still takes it from the bus: a composed estimator and controller wait for the
//! separate reference's answer to each pose.
//!
//! The input that starts a period is the first node's: the estimator's closing message (the
//! true pose, or hw-io's tick), the reference's pose, the controller's reference. Which
//! messages a node takes, skips and answers is the node's alone, composed or not, so lockstep
//! runs are `furrow sim`'s for every composition.

use std::time::{Duration, Instant};

use furrow_control::config::{HwKind, RuntimeConfig};
use furrow_control::msg::status_flags::{DEAD_RECKONING, POSE_STALE, SPEED_LIMITED};
use furrow_control::msg::{
    param_source, topic, CommandMsg, GpsFixMsg, ParamMsg, PoseMsg, Process, ReferenceMsg, Stamped,
    TickMsg, TrackingErrorMsg, WheelsMsg, STOP_SEQ,
};
use furrow_control::node::{ControllerNode, EstimatorNode, ReferenceNode};
use furrow_control::Scenario;

use super::node::{take_seq, Node, NodeOptions};
use crate::clock::ClockMode;
use crate::error::{Error, Result};
use crate::ipc::{Port, Receiver, Sender};

/// Runs the node `process` alone (`furrow estimator|reference|controller`) until a stop is
/// requested.
pub fn alone(opts: &NodeOptions, process: Process) -> Result<()> {
    let scenario = Scenario::load(&opts.config, &opts.set)?;
    if scenario.config.runtime.composed().contains(&process) {
        return Err(Error::Run(format!(
            "{}: runtime.compose runs {} in the composed process (`furrow composed`), not alone: \
             start that, or take it out of runtime.compose",
            opts.config.display(),
            process.name()
        )));
    }
    run(opts, scenario, &[process])
}

/// Runs the nodes of `runtime.compose` in this process (`furrow composed`) until a stop is
/// requested.
pub fn composed(opts: &NodeOptions) -> Result<()> {
    let scenario = Scenario::load(&opts.config, &opts.set)?;
    let members = scenario.config.runtime.composed();
    run(opts, scenario, &members)
}

/// Runs `members` (control nodes, in any order) in this process.
fn run(opts: &NodeOptions, scenario: Scenario, members: &[Process]) -> Result<()> {
    let members: Vec<Process> = Process::CHAIN
        .into_iter()
        .filter(|p| members.contains(p))
        .collect();
    if members.is_empty() {
        return Err(Error::Run(
            "no control node to run: runtime.compose is empty (list the nodes to compose, e.g. \
             compose = [\"estimator\", \"reference\", \"controller\"])"
                .into(),
        ));
    }
    Chain::open(opts, &scenario, &members)?.run()
}

/// Who reads a channel, by the deployment: the receivers each sender waits for.
struct Readers {
    /// `/pose`: the logger, the reference unless composed with the estimator, the controller
    /// unless composed with the estimator or the reference.
    pose: usize,
    /// `/reference`: the logger, the controller unless composed with the reference.
    reference: usize,
}

impl Readers {
    fn of(rt: &RuntimeConfig) -> Self {
        let apart = |a, b| rt.host_of(a) != rt.host_of(b);
        let (e, r, c) = (Process::Estimator, Process::Reference, Process::Controller);
        Readers {
            pose: 1 + apart(r, e) as usize + (apart(c, e) && apart(c, r)) as usize,
            reference: 1 + apart(c, r) as usize,
        }
    }
}

/// What closes the estimator's period: the simulator's true pose, or real hardware's tick.
enum Closer {
    Truth(Receiver<PoseMsg>),
    Tick(Receiver<TickMsg>),
}

struct Estimator {
    node: Node,
    closer: Closer,
    wheels_rx: Receiver<WheelsMsg>,
    gps_rx: Receiver<GpsFixMsg>,
    pose_tx: Sender<PoseMsg>,
    est: EstimatorNode,
}

struct Reference {
    node: Node,
    /// `None`: the pose comes from the estimator in this process.
    pose_rx: Option<Receiver<PoseMsg>>,
    ref_tx: Sender<ReferenceMsg>,
    gen: ReferenceNode,
}

struct Controller {
    node: Node,
    /// `None`: the pose comes from a node in this process.
    pose_rx: Option<Receiver<PoseMsg>>,
    /// `None`: the reference comes from the reference in this process.
    ref_rx: Option<Receiver<ReferenceMsg>>,
    err_tx: Sender<TrackingErrorMsg>,
    cmd_tx: Sender<CommandMsg>,
    /// Parameter changes asked for (the live view) and applied (for the log).
    params_rx: Receiver<ParamMsg>,
    params_tx: Sender<ParamMsg>,
    ctl: ControllerNode,
    pending_pose: Option<PoseMsg>,
    pending_ref: Option<ReferenceMsg>,
    skipped: u64,
    /// The last pose answered: its age says when the input went stale.
    last: Option<PoseMsg>,
    stop_seq: u64,
}

/// A period's input, as the first node takes it.
enum Input {
    Truth(PoseMsg),
    Tick(TickMsg),
    Pose(PoseMsg),
    Reference(ReferenceMsg),
}

struct Chain {
    estimator: Option<Estimator>,
    reference: Option<Reference>,
    controller: Option<Controller>,
    /// A restarted process that runs the controller is handed what its predecessor left
    /// unread (up to the channel's history) with its first input. In real time only the newest
    /// is still of now: the older ones would each be answered late, with a stop for a stale
    /// pose. In lockstep every period is answered.
    newest_only: bool,
    clock: ClockMode,
}

impl Chain {
    /// Joins every member's node, creates every port (all of them before any waits for its
    /// receivers: a composed node may be one of them) and connects.
    fn open(opts: &NodeOptions, scenario: &Scenario, members: &[Process]) -> Result<Chain> {
        let rt = &scenario.config.runtime;
        let readers = Readers::of(rt);
        let has = |p| members.contains(&p);
        let join = |p| Node::join(opts, scenario.clone(), p);
        let estimator = if has(Process::Estimator) {
            let node = join(Process::Estimator)?;
            let bus = &node.bus;
            let closer = match scenario.config.hw.kind {
                HwKind::Sim => Closer::Truth(bus.receiver(topic::POSE_TRUTH)?),
                HwKind::Serial => Closer::Tick(bus.receiver(topic::TICK)?),
            };
            let (wheels_rx, gps_rx) = (bus.receiver(topic::WHEELS)?, bus.receiver(topic::GPS)?);
            let pose_tx = bus.sender(topic::POSE)?;
            let est = match &opts.resume_pose {
                Some(last) => EstimatorNode::resume(&scenario.config, node.origin_ns, last)?,
                None => EstimatorNode::new(&scenario.config, node.origin_ns)?,
            };
            Some(Estimator {
                closer,
                wheels_rx,
                gps_rx,
                pose_tx,
                est,
                node,
            })
        } else {
            None
        };
        let reference = if has(Process::Reference) {
            let node = join(Process::Reference)?;
            let pose_rx = (!has(Process::Estimator))
                .then(|| node.bus.receiver(topic::POSE))
                .transpose()?;
            Some(Reference {
                pose_rx,
                ref_tx: node.bus.sender(topic::REFERENCE)?,
                gen: ReferenceNode::new(scenario, node.origin_ns)?,
                node,
            })
        } else {
            None
        };
        let controller = if has(Process::Controller) {
            let node = join(Process::Controller)?;
            let timeout = match opts.clock {
                // Simulated time never goes stale.
                ClockMode::Lockstep => f64::INFINITY,
                ClockMode::Realtime => rt.pose_timeout_s,
            };
            let pose_rx = (!has(Process::Estimator) && !has(Process::Reference))
                .then(|| node.bus.receiver(topic::POSE))
                .transpose()?;
            let ref_rx = (!has(Process::Reference))
                .then(|| node.bus.receiver(topic::REFERENCE))
                .transpose()?;
            Some(Controller {
                pose_rx,
                ref_rx,
                err_tx: node.bus.sender(topic::TRACKING_ERROR)?,
                cmd_tx: node.bus.sender(topic::COMMAND)?,
                params_rx: node.bus.receiver(topic::PARAMS_SET)?,
                params_tx: node.bus.sender(topic::PARAMS)?,
                ctl: ControllerNode::new(scenario, timeout),
                pending_pose: None,
                pending_ref: None,
                skipped: 0,
                last: None,
                stop_seq: STOP_SEQ,
                node,
            })
        } else {
            None
        };
        let newest_only = opts.clock == ClockMode::Realtime && controller.is_some();
        let mut chain = Chain {
            estimator,
            reference,
            controller,
            newest_only,
            clock: opts.clock,
        };
        if let Some(e) = &mut chain.estimator {
            e.node.wait_connected(&[(&e.pose_tx, readers.pose)])?;
        }
        if let Some(r) = &mut chain.reference {
            r.node.wait_connected(&[(&r.ref_tx, readers.reference)])?;
        }
        if let Some(c) = &mut chain.controller {
            // Logger reads the error and the parameter changes; hw-io and logger the command.
            let expected: [(&dyn Port, usize); 3] =
                [(&c.err_tx, 1), (&c.cmd_tx, 2), (&c.params_tx, 1)];
            c.node.wait_connected(&expected)?;
        }
        Ok(chain)
    }

    /// The node of the first member, which waits for the period's input.
    fn first(&mut self) -> &mut Node {
        match (
            &mut self.estimator,
            &mut self.reference,
            &mut self.controller,
        ) {
            (Some(e), _, _) => &mut e.node,
            (None, Some(r), _) => &mut r.node,
            (None, None, Some(c)) => &mut c.node,
            (None, None, None) => unreachable!("a chain has at least one member"),
        }
    }

    fn nodes(&mut self) -> impl Iterator<Item = &mut Node> {
        let e = self.estimator.as_mut().map(|e| &mut e.node);
        let r = self.reference.as_mut().map(|r| &mut r.node);
        let c = self.controller.as_mut().map(|c| &mut c.node);
        e.into_iter().chain(r).chain(c)
    }

    /// The first node's input within `timeout`; `None` when none came.
    fn wait(&mut self, timeout: Duration) -> Result<Option<Input>> {
        let newest = std::mem::take(&mut self.newest_only);
        let mut skipped = 0;
        let input = if let Some(e) = &mut self.estimator {
            match &e.closer {
                Closer::Truth(rx) => {
                    take(&mut e.node, rx, timeout, newest, &mut skipped)?.map(Input::Truth)
                }
                Closer::Tick(rx) => {
                    take(&mut e.node, rx, timeout, newest, &mut skipped)?.map(Input::Tick)
                }
            }
        } else if let Some(r) = &mut self.reference {
            let rx = r
                .pose_rx
                .as_ref()
                .expect("a first reference reads the pose");
            take(&mut r.node, rx, timeout, newest, &mut skipped)?.map(Input::Pose)
        } else {
            let c = self.controller.as_mut().expect("a chain has a member");
            let rx = c
                .ref_rx
                .as_ref()
                .expect("a first controller reads the reference");
            take(&mut c.node, rx, timeout, newest, &mut skipped)?.map(Input::Reference)
        };
        if let Some(c) = &mut self.controller {
            c.skipped += skipped;
        }
        // Until the first input came.
        self.newest_only = newest && input.is_none();
        Ok(input)
    }

    /// The channel the first node waits on.
    fn waits_on(&self) -> u32 {
        match (&self.estimator, &self.reference, &self.controller) {
            (Some(e), _, _) => match &e.closer {
                Closer::Truth(rx) => rx.code(),
                Closer::Tick(rx) => rx.code(),
            },
            (None, Some(r), _) => r.pose_rx.as_ref().map_or(0, Receiver::code),
            (None, None, Some(c)) => c.ref_rx.as_ref().map_or(0, Receiver::code),
            (None, None, None) => 0,
        }
    }

    fn run(mut self) -> Result<()> {
        // The controller's stale-pose stop is checked every 20 ms without input; the others
        // only keep their heartbeat.
        let timeout = Duration::from_millis(if self.controller.is_some() { 20 } else { 100 });
        loop {
            if self.first().bus.stop_requested() {
                return Ok(());
            }
            match self.wait(timeout)? {
                Some(input) => {
                    self.first().status.waiting_on = 0;
                    self.period(input)?;
                }
                None => {
                    let code = self.waits_on();
                    let first = self.first();
                    if first.status.waiting_on == 0 {
                        first.status.waiting_on = code;
                    }
                    for n in self.nodes() {
                        n.set_state(n.status.state)?;
                    }
                    if let Some(c) = &mut self.controller {
                        c.stop_if_stale()?;
                    }
                }
            }
            if let Some(c) = &mut self.controller {
                c.report()?;
            }
        }
    }

    /// One input through every member. When the controller has its reference from this
    /// process, no other process waits on the pose or the reference for the command, so they
    /// are published after it, off the path to the wheels (stamped when they were computed).
    fn period(&mut self, input: Input) -> Result<()> {
        let realtime = self.clock == ClockMode::Realtime;
        let after_command = self.reference.is_some() && self.controller.is_some();
        let (mut pose, mut reference, mut valid_ns) = (None, None, 0);
        match input {
            Input::Truth(t) => {
                let e = self
                    .estimator
                    .as_mut()
                    .expect("the estimator takes the truth");
                e.drain()?;
                pose = Some(e.stamp(e.est.pose(&t), realtime));
                valid_ns = t.valid_ns;
            }
            Input::Tick(t) => {
                let e = self
                    .estimator
                    .as_mut()
                    .expect("the estimator takes the tick");
                e.drain()?;
                pose = Some(e.stamp(e.est.pose_for_tick(&t), realtime));
                valid_ns = t.valid_ns;
            }
            Input::Pose(p) => pose = Some(p),
            Input::Reference(r) => reference = Some(r),
        }
        let mut own_pose = self.estimator.as_mut().zip(pose);
        if !after_command {
            if let Some((e, p)) = own_pose.take() {
                e.publish(&p, valid_ns)?;
            }
        }
        if let (Some(r), Some(p)) = (&mut self.reference, &pose) {
            reference = r.compute(p, realtime);
            match reference {
                Some(m) if !after_command => r.publish(&m)?,
                Some(_) => {}
                None => {
                    // Refused (not finite): nothing for the controller either, as apart.
                    if let Some((e, p)) = own_pose {
                        e.publish(&p, valid_ns)?;
                    }
                    return Ok(());
                }
            }
        }
        if let Some(c) = &mut self.controller {
            c.step(pose, reference, realtime)?;
        }
        if let Some((e, p)) = own_pose {
            e.publish(&p, valid_ns)?;
        }
        if let (true, Some(r), Some(m)) = (after_command, &mut self.reference, reference) {
            r.publish(&m)?;
        }
        Ok(())
    }
}

/// The next message on `rx` within `timeout`; with `newest`, the newest queued behind it
/// instead, counting the ones skipped.
fn take<T: Copy + std::fmt::Debug + crate::ipc::ZeroCopySend>(
    node: &mut Node,
    rx: &Receiver<T>,
    timeout: Duration,
    newest: bool,
    skipped: &mut u64,
) -> Result<Option<T>> {
    let Some(mut m) = node.wake.wait(rx, timeout)? else {
        return Ok(None);
    };
    if newest {
        while let Some(newer) = rx.try_recv()? {
            *skipped += 1;
            m = newer;
        }
    }
    Ok(Some(m))
}

impl Estimator {
    /// The sensor messages of the period, queued before its closing message.
    fn drain(&mut self) -> Result<()> {
        while let Some(w) = self.wheels_rx.try_recv()? {
            self.est.on_wheels(&w);
        }
        while let Some(g) = self.gps_rx.try_recv()? {
            self.est.on_gps(&g);
        }
        Ok(())
    }

    /// In real time the pose is stamped when it is computed.
    fn stamp(&self, mut pose: PoseMsg, realtime: bool) -> PoseMsg {
        if realtime {
            pose.publish_ns = self.node.now(0);
        }
        pose
    }

    /// Sends the pose of the period that began at `valid_ns` and reports on `/status`.
    fn publish(&mut self, pose: &PoseMsg, valid_ns: u64) -> Result<()> {
        self.pose_tx.send(pose)?;
        let n = &mut self.node;
        n.status.periods += 1;
        n.loop_started();
        n.status.rejected = self.est.rejected;
        n.set_flags(self.est.flags(valid_ns))
    }
}

impl Reference {
    /// The reference of `pose`, stamped in real time; `None` for a pose that is not finite
    /// (refused).
    fn compute(&mut self, pose: &PoseMsg, realtime: bool) -> Option<ReferenceMsg> {
        if !pose.is_finite() {
            self.node.status.rejected += 1;
            return None;
        }
        let mut r = self.gen.step(pose);
        if realtime {
            r.publish_ns = self.node.now(0);
        }
        Some(r)
    }

    /// Sends the reference and reports on `/status`.
    fn publish(&mut self, r: &ReferenceMsg) -> Result<()> {
        self.ref_tx.send(r)?;
        let n = &mut self.node;
        n.status.periods += 1;
        n.loop_started();
        n.set_state(n.status.state)
    }
}

impl Controller {
    /// Answers a period: the pose and the reference of one sequence number, each taken from
    /// the bus when no member of this process gave it.
    fn step(
        &mut self,
        pose: Option<PoseMsg>,
        reference: Option<ReferenceMsg>,
        realtime: bool,
    ) -> Result<()> {
        let (p, r) = match (pose, reference) {
            (Some(p), Some(r)) => (p, r),
            // The reference of a period follows its pose, so the pose is already queued.
            (None, Some(r)) => {
                let rx = self
                    .pose_rx
                    .as_ref()
                    .expect("the pose is read from the bus");
                match take_seq(rx, &mut self.pending_pose, r.seq, &mut self.skipped)? {
                    Some(p) => (p, r),
                    None => return self.missing(rx.code()),
                }
            }
            // The separate reference answers the pose this process just published.
            (Some(p), None) => match self.answer_of(&p, realtime)? {
                Some(r) => (p, r),
                None => {
                    let code = self.ref_rx.as_ref().map_or(0, Receiver::code);
                    self.missing(code)?;
                    return self.stop_if_stale();
                }
            },
            (None, None) => return Ok(()),
        };
        self.node.status.waiting_on = 0;
        let now = if realtime {
            self.node.now(0)
        } else {
            p.publish_ns
        };
        // Live parameter changes take effect at this period's boundary, a bounded number of
        // them (the rest wait in the channel for the next period).
        while self.ctl.takes_live() {
            let Some(m) = self.params_rx.try_recv()? else {
                break;
            };
            if let Err(e) = self
                .ctl
                .set_param(m.param, m.value, param_source::LIVE, m.asked_ns, &p)
            {
                // The live view validated it; a refusal here means the two disagree.
                eprintln!("controller: parameter change refused: {e}");
            }
        }
        let (e, c) = self.ctl.step(&p, &r, now);
        // Before the command: a logger that has the command has the changes it ran with.
        for m in self.ctl.take_applied() {
            self.params_tx.send(&m)?;
        }
        self.err_tx.send(&e)?;
        self.cmd_tx.send(&c)?;
        self.last = Some(p);
        self.node.status.periods += 1;
        self.node.loop_started();
        Ok(())
    }

    /// The separate reference's answer to `pose`, which nothing says has been sent yet. In
    /// lockstep it is waited for as long as it takes (the period cannot go on without it),
    /// keeping the heartbeat. In real time it is waited for until the next period is due at
    /// most: the estimator in this process must take the next period's input on time, and a
    /// reference that is down must not hold the poses up.
    fn answer_of(&mut self, pose: &PoseMsg, realtime: bool) -> Result<Option<ReferenceMsg>> {
        let seq = pose.seq;
        let rx = self
            .ref_rx
            .as_ref()
            .expect("the reference is read from the bus");
        // A period after the pose was published, on one clock (its nominal `valid_ns` may be
        // off the wall clock).
        let next_due = pose.publish_ns + self.node.scenario.config.sim.period_ns();
        let until = Instant::now()
            + Duration::from_nanos(next_due.saturating_sub(self.node.now(pose.publish_ns)));
        loop {
            let m = match self.pending_ref.take() {
                Some(m) => Some(m),
                None => rx.try_recv()?,
            };
            match m {
                Some(m) if m.seq == seq => return Ok(Some(m)),
                Some(m) if m.seq > seq => {
                    self.pending_ref = Some(m);
                    return Ok(None);
                }
                Some(_) => {
                    self.skipped += 1;
                    continue;
                }
                None => {}
            }
            let left = until.saturating_duration_since(Instant::now());
            if (realtime && left.is_zero()) || self.node.bus.stop_requested() {
                return Ok(None);
            }
            let wait = if realtime {
                left
            } else {
                Duration::from_millis(100)
            };
            match rx.wait(wait)? {
                Some(m) => self.pending_ref = Some(m),
                None if !realtime => self.node.waiting(rx)?,
                None => {}
            }
        }
    }

    /// In lockstep this period is not answered: says what is missing.
    fn missing(&mut self, code: u32) -> Result<()> {
        self.node.status.waiting_on = code;
        Ok(())
    }

    /// In real time: the last pose answered was published longer ago than the pose timeout (simulated time never goes stale). Its publish time, not its `valid_ns`: both ends
    /// on the wall clock, which may be slewed or stepped against the periods' nominal times.
    fn stale(&self) -> bool {
        // The controller's timeout: the config's, or a live change to it.
        let timeout_ns = self.ctl.pose_timeout_ns();
        self.last.is_some_and(|p| {
            self.node.clock == ClockMode::Realtime
                && self.node.now(0).saturating_sub(p.publish_ns) > timeout_ns
        })
    }

    /// No input for a while (estimator or reference down). Nothing is sent until the pose is
    /// stale, so hw-io's command watchdog stops the wheels after `command_timeout_s` (a command
    /// re-computed from old input would keep them going); then zero commands keep them
    /// stopped, hw-io ramping the wheels down.
    fn stop_if_stale(&mut self) -> Result<()> {
        if let (Some(p), true) = (self.last, self.stale()) {
            let mut c = CommandMsg::default();
            c.stamp(self.stop_seq, p.valid_ns, self.node.now(0));
            self.stop_seq += 1;
            self.cmd_tx.send(&c)?;
        }
        Ok(())
    }

    /// The counters and flags on `/status`.
    fn report(&mut self) -> Result<()> {
        let flags = if self.stale() { POSE_STALE } else { 0 }
            | if self.ctl.dead_reckoning {
                DEAD_RECKONING
            } else {
                0
            }
            | if self.ctl.speed_limited {
                SPEED_LIMITED
            } else {
                0
            };
        let n = &mut self.node;
        n.status.watchdog_fired = self.ctl.stale_poses;
        n.status.rejected = self.ctl.rejected;
        n.status.dropped = self.skipped;
        n.set_flags(flags)
    }
}
