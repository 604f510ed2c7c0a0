//! The machine a benchmark ran on, recorded with every result so a figure can be repeated.

use serde::Serialize;

/// CPU, cores, kernel and what real-time privileges this process would get.
#[derive(Debug, Clone, Serialize)]
pub struct Machine {
    pub cpu_model: String,
    /// Online logical CPUs.
    pub logical_cpus: usize,
    /// Physical cores (distinct `physical id`/`core id` pairs in /proc/cpuinfo).
    pub physical_cores: usize,
    /// `uname -r`.
    pub kernel: String,
    /// `uname -v` (shows the preemption model, e.g. PREEMPT_DYNAMIC).
    pub kernel_version: String,
    /// The CPU reports running under a hypervisor.
    pub virtualized: bool,
    /// SCHED_FIFO was granted to a probe thread.
    pub sched_fifo_granted: bool,
    /// mlock of a probe page was granted (mlockall needs the same privilege).
    pub mlock_granted: bool,
    /// 1-minute load average when the run started: other work on the machine skews figures.
    pub load_avg_1m: f64,
    pub furrow_version: String,
}

fn uname() -> (String, String) {
    // SAFETY: uname fills the struct we own; its fields are NUL-terminated C strings.
    unsafe {
        let mut u: libc::utsname = std::mem::zeroed();
        if libc::uname(&mut u) != 0 {
            return ("unknown".into(), "unknown".into());
        }
        let s = |f: &[libc::c_char]| {
            std::ffi::CStr::from_ptr(f.as_ptr())
                .to_string_lossy()
                .into_owned()
        };
        (s(&u.release), s(&u.version))
    }
}

/// SCHED_FIFO on a throw-away thread, so the calling process keeps its own policy.
fn probe_fifo() -> bool {
    std::thread::spawn(|| {
        let p = libc::sched_param { sched_priority: 1 };
        // SAFETY: sets the policy of this short-lived thread only.
        unsafe { libc::pthread_setschedparam(libc::pthread_self(), libc::SCHED_FIFO, &p) == 0 }
    })
    .join()
    .unwrap_or(false)
}

fn probe_mlock() -> bool {
    let page = vec![0u8; 4096];
    // SAFETY: locks and unlocks a buffer we own and keep alive across both calls.
    unsafe {
        let ok = libc::mlock(page.as_ptr().cast(), page.len()) == 0;
        if ok {
            libc::munlock(page.as_ptr().cast(), page.len());
        }
        ok
    }
}

impl Machine {
    pub fn detect() -> Machine {
        let cpuinfo = std::fs::read_to_string("/proc/cpuinfo").unwrap_or_default();
        let field = |line: &str| line.split_once(':').map(|(_, v)| v.trim().to_string());
        let cpu_model = cpuinfo
            .lines()
            .find(|l| l.starts_with("model name"))
            .and_then(field)
            .unwrap_or_else(|| "unknown".into());
        let mut cores = std::collections::BTreeSet::new();
        let mut phys = String::new();
        for l in cpuinfo.lines() {
            if l.starts_with("physical id") {
                phys = field(l).unwrap_or_default();
            } else if l.starts_with("core id") {
                cores.insert((phys.clone(), field(l).unwrap_or_default()));
            }
        }
        // SAFETY: sysconf has no preconditions.
        let online = unsafe { libc::sysconf(libc::_SC_NPROCESSORS_ONLN) };
        let logical_cpus = usize::try_from(online).unwrap_or(1).max(1);
        let (kernel, kernel_version) = uname();
        Machine {
            cpu_model,
            logical_cpus,
            physical_cores: cores.len().max(1),
            kernel,
            kernel_version,
            virtualized: cpuinfo.contains(" hypervisor"),
            sched_fifo_granted: probe_fifo(),
            mlock_granted: probe_mlock(),
            load_avg_1m: std::fs::read_to_string("/proc/loadavg")
                .ok()
                .and_then(|s| s.split_whitespace().next()?.parse().ok())
                .unwrap_or(f64::NAN),
            furrow_version: env!("CARGO_PKG_VERSION").into(),
        }
    }

    /// One line for the head of every table.
    pub fn line(&self) -> String {
        format!(
            "{}, {} logical CPUs ({} cores){}, Linux {}, SCHED_FIFO {}, mlock {}, load {:.2}",
            self.cpu_model,
            self.logical_cpus,
            self.physical_cores,
            if self.virtualized {
                ", virtualized"
            } else {
                ""
            },
            self.kernel,
            if self.sched_fifo_granted {
                "granted"
            } else {
                "refused"
            },
            if self.mlock_granted {
                "granted"
            } else {
                "refused"
            },
            self.load_avg_1m,
        )
    }
}
