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

/// CPU time, to tell what else ran on the machine during a benchmark.
pub struct CpuMark {
    busy_s: f64,
    steal_s: f64,
    own_s: f64,
    at: std::time::Instant,
}

/// What ran beside a benchmark: CPU seconds of other processes, and time the hypervisor gave
/// this VM's CPUs to others (steal).
#[derive(Debug, Clone, Serialize)]
pub struct OtherLoad {
    pub wall_s: f64,
    pub other_processes_cpu_s: f64,
    pub steal_s: f64,
}

impl CpuMark {
    pub fn now() -> CpuMark {
        // The first line of /proc/stat: user nice system idle iowait irq softirq steal ...
        let stat = std::fs::read_to_string("/proc/stat").unwrap_or_default();
        let f: Vec<f64> = stat
            .lines()
            .next()
            .unwrap_or("")
            .split_whitespace()
            .skip(1)
            .map(|x| x.parse().unwrap_or(0.0))
            .collect();
        let at = |i: usize| f.get(i).copied().unwrap_or(0.0);
        // SAFETY: sysconf has no preconditions.
        let hz = unsafe { libc::sysconf(libc::_SC_CLK_TCK) }.max(1) as f64;
        let rusage = |who| {
            // SAFETY: getrusage fills the struct we own.
            let r = unsafe {
                let mut r: libc::rusage = std::mem::zeroed();
                libc::getrusage(who, &mut r);
                r
            };
            let t = |t: libc::timeval| t.tv_sec as f64 + t.tv_usec as f64 * 1e-6;
            t(r.ru_utime) + t(r.ru_stime)
        };
        CpuMark {
            busy_s: (at(0) + at(1) + at(2) + at(5) + at(6)) / hz,
            steal_s: at(7) / hz,
            // Children count once reaped, and every benchmark reaps its own.
            own_s: rusage(libc::RUSAGE_SELF) + rusage(libc::RUSAGE_CHILDREN),
            at: std::time::Instant::now(),
        }
    }

    /// Since `self`.
    pub fn other_load(&self) -> OtherLoad {
        let now = CpuMark::now();
        OtherLoad {
            wall_s: now.at.duration_since(self.at).as_secs_f64(),
            // Tick-granular (10 ms per CPU): small negatives are rounding.
            other_processes_cpu_s: ((now.busy_s - self.busy_s) - (now.own_s - self.own_s)).max(0.0),
            steal_s: now.steal_s - self.steal_s,
        }
    }
}
