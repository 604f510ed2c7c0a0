//! Clocks of the runtime: simulated (lockstep) or CLOCK_MONOTONIC/CLOCK_REALTIME (realtime).

/// Which clock the stack runs on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ClockMode {
    /// Simulated time; the plant waits for each period's command. Deterministic.
    Lockstep,
    /// Wall-clock periods with absolute deadlines.
    Realtime,
}

impl ClockMode {
    pub fn name(self) -> &'static str {
        match self {
            ClockMode::Lockstep => "lockstep",
            ClockMode::Realtime => "realtime",
        }
    }
}

fn now(clock: libc::clockid_t) -> u64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: clock_gettime writes the timespec we own; these clocks always exist on Linux.
    unsafe { libc::clock_gettime(clock, &mut ts) };
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

/// CLOCK_REALTIME in ns since the Unix epoch: the stamps of a realtime run, so logs show the
/// real date.
pub fn realtime_ns() -> u64 {
    now(libc::CLOCK_REALTIME)
}

/// CLOCK_MONOTONIC in ns: deadlines, immune to clock steps.
pub fn monotonic_ns() -> u64 {
    now(libc::CLOCK_MONOTONIC)
}

/// Sleeps until the absolute CLOCK_MONOTONIC time `deadline_ns` (clock_nanosleep with
/// TIMER_ABSTIME, so lateness does not accumulate over periods).
pub fn sleep_until(deadline_ns: u64) {
    let ts = libc::timespec {
        tv_sec: (deadline_ns / 1_000_000_000) as libc::time_t,
        tv_nsec: (deadline_ns % 1_000_000_000) as libc::c_long,
    };
    loop {
        // SAFETY: plain syscall on a timespec we own; a null remainder is allowed with ABSTIME.
        let r = unsafe {
            libc::clock_nanosleep(
                libc::CLOCK_MONOTONIC,
                libc::TIMER_ABSTIME,
                &ts,
                std::ptr::null_mut(),
            )
        };
        if r != libc::EINTR {
            break;
        }
    }
}

/// Applies a process's real-time settings: 1 ns timer slack, CPU pinning, SCHED_FIFO, mlockall.
/// Each refusal gives one warning and the process goes on without it. Returns whether
/// SCHED_FIFO was granted.
pub fn apply_realtime(process: &str, rt: &furrow_runtime::config::RtSettings) -> bool {
    // The kernel may defer a normal thread's timed wake-up by its timer slack (50 µs by
    // default) to batch timers; a control loop wants its deadline (`furrow bench loop`: 1 kHz
    // lateness p50 88 → 40 µs). SCHED_FIFO threads have no slack anyway. Threads started later
    // inherit it.
    // SAFETY: prctl(PR_SET_TIMERSLACK) on this thread; plain integer arguments.
    unsafe { libc::prctl(libc::PR_SET_TIMERSLACK, 1 as libc::c_ulong, 0, 0, 0) };
    if let Some(cpu) = rt.cpu {
        // SAFETY: CPU_SET on a zeroed local set, then sched_setaffinity for this process.
        let ok = unsafe {
            let mut set: libc::cpu_set_t = std::mem::zeroed();
            libc::CPU_SET(cpu, &mut set);
            libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set) == 0
        };
        if !ok {
            eprintln!(
                "warning: {process}: pinning to CPU {cpu} refused ({}); running unpinned",
                std::io::Error::last_os_error()
            );
        }
    }
    let priority = rt.sched_fifo_priority;
    let lock_memory = rt.mlockall.unwrap_or(false);
    let mut granted = false;
    if let Some(p) = priority {
        let param = libc::sched_param { sched_priority: p };
        // SAFETY: sets this process's scheduling policy; param is a valid struct.
        if unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) } == 0 {
            granted = true;
        } else {
            eprintln!(
                "warning: {process}: SCHED_FIFO priority {p} refused ({}); running with normal scheduling",
                std::io::Error::last_os_error()
            );
        }
    }
    if lock_memory {
        // SAFETY: mlockall has no memory-safety preconditions.
        if unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) } != 0 {
            eprintln!(
                "warning: {process}: mlockall refused ({}); memory may be paged",
                std::io::Error::last_os_error()
            );
        }
    }
    granted
}
