//! A process's real-time settings: timer slack, CPU pinning, SCHED_FIFO and mlockall.

use furrow_control::config::RtSettings;

/// Applies a process's real-time settings: 1 ns timer slack, CPU pinning, SCHED_FIFO, mlockall.
/// Each refusal gives one warning naming `process` and it goes on without it. Returns whether
/// SCHED_FIFO was granted.
pub fn apply(process: &str, rt: &RtSettings) -> bool {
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

/// Keeps the calling thread, and the threads and children it starts from now on (they inherit
/// it), off `cpu`: the control path's own core (`runtime.spin_cpu`), which the process that
/// polls there pins itself to. The launcher calls it before it starts any. A warning, and
/// nothing changed, when `cpu` is the only CPU this thread may use.
pub fn keep_off(cpu: usize) {
    // SAFETY: sched_getaffinity/sched_setaffinity of this thread on a local set; CPU_CLR and
    // CPU_COUNT on that set (`cpu` is validated below 1024, CPU_SETSIZE).
    unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        let size = std::mem::size_of::<libc::cpu_set_t>();
        if libc::sched_getaffinity(0, size, &mut set) != 0 {
            return;
        }
        libc::CPU_CLR(cpu, &mut set);
        if libc::CPU_COUNT(&set) == 0 {
            eprintln!(
                "warning: runtime.spin_cpu = {cpu} is the only CPU this run may use; the other \
                 processes share it with the polling one"
            );
            return;
        }
        if libc::sched_setaffinity(0, size, &set) != 0 {
            eprintln!(
                "warning: cannot keep the other processes off CPU {cpu} ({}); they share it with \
                 the polling one",
                std::io::Error::last_os_error()
            );
        }
    }
}
