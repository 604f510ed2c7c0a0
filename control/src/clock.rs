//! The two clocks a run can be on; the runtime runs on it, the log records it.

/// Which clock the stack runs on.
///
/// ```
/// use furrow_control::clock::ClockMode;
/// assert_eq!(ClockMode::from_name("realtime"), Some(ClockMode::Realtime));
/// assert_eq!(ClockMode::Lockstep.name(), "lockstep");
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ClockMode {
    /// Simulated time; the plant waits for each period's command. Deterministic.
    Lockstep,
    /// Wall-clock periods with absolute deadlines.
    Realtime,
}

impl ClockMode {
    /// Both, in the order the command line lists them.
    pub const ALL: [ClockMode; 2] = [ClockMode::Lockstep, ClockMode::Realtime];

    /// `lockstep` or `realtime`, as the command line and the log name it.
    pub fn name(self) -> &'static str {
        match self {
            ClockMode::Lockstep => "lockstep",
            ClockMode::Realtime => "realtime",
        }
    }

    /// The clock of a name.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|c| c.name() == name)
    }
}
