//! The wake-up of a process that waits for one message per control period.
//!
//! Blocking on the event service costs a futex/socket wake-up and a reschedule (tens of µs
//! on a loaded 2-core machine, and its tail is the scheduler's); polling all the time burns a
//! core. [`PeriodicWait`] does both where each pays: it blocks until `spin` before the
//! message is due (one period after the previous one arrived), then polls the subscriber
//! without sleeping until it arrives or `spin` after it was due, then blocks again. A message
//! that comes early still wakes the blocking part at once. `spin = 0` only blocks;
//! [`PeriodicWait::polling`] never blocks (a process with a core of its own).

use crate::error::Error;
use crate::ipc::{Receiver, ZeroCopySend};
use core::fmt::Debug;
use std::time::{Duration, Instant};

/// Spin-then-block waiting for a periodic channel.
#[derive(Debug, Clone)]
pub struct PeriodicWait {
    period: Duration,
    spin: Duration,
    last: Option<Instant>,
    /// Poll for the whole timeout, never block.
    always: bool,
    /// Messages taken while polling.
    pub spun: u64,
    /// Messages taken after blocking.
    pub blocked: u64,
}

impl PeriodicWait {
    /// Messages every `period`; poll for `spin` either side of the expected arrival.
    pub fn new(period: Duration, spin: Duration) -> Self {
        PeriodicWait {
            period,
            spin,
            last: None,
            always: false,
            spun: 0,
            blocked: 0,
        }
    }

    /// Polls the subscriber for the whole timeout, never blocking: the wake-up costs no
    /// reschedule, and the process burns its core.
    pub fn polling() -> Self {
        PeriodicWait {
            always: true,
            ..Self::new(Duration::ZERO, Duration::ZERO)
        }
    }

    /// The next message within `timeout`, as [`Receiver::wait`].
    pub fn wait<T: ZeroCopySend + Debug + Copy + 'static>(
        &mut self,
        rx: &Receiver<T>,
        timeout: Duration,
    ) -> Result<Option<T>, Error> {
        let start = Instant::now();
        let deadline = start + timeout;
        if self.always {
            return self.poll_until(rx, deadline);
        }
        if let (Some(last), false) = (self.last, self.spin.is_zero()) {
            let due = last + self.period;
            let from = due.checked_sub(self.spin).unwrap_or(due).min(deadline);
            let until = (due + self.spin).min(deadline);
            if start < from {
                if let Some(m) = rx.wait(from - start)? {
                    return Ok(Some(self.arrived(m, false)));
                }
            }
            while Instant::now() < until {
                if let Some(m) = rx.try_recv()? {
                    return Ok(Some(self.arrived(m, true)));
                }
                core::hint::spin_loop();
            }
        }
        let left = deadline.saturating_duration_since(Instant::now());
        Ok(rx.wait(left)?.map(|m| self.arrived(m, false)))
    }

    /// Polls `rx` until a message arrives or `deadline` passes.
    pub fn poll_until<T: ZeroCopySend + Debug + Copy + 'static>(
        &mut self,
        rx: &Receiver<T>,
        deadline: Instant,
    ) -> Result<Option<T>, Error> {
        loop {
            if let Some(m) = rx.try_recv()? {
                // Now and then, the wake-ups no wait will take: a poller's event queue stays
                // full otherwise (iceoryx2 0.10 then drops each notification with a warning in
                // its log). Every 64th message: a system call off the others.
                if self.spun.is_multiple_of(64) {
                    rx.drain_wake_ups()?;
                }
                return Ok(Some(self.arrived(m, true)));
            }
            if Instant::now() >= deadline {
                return Ok(None);
            }
            core::hint::spin_loop();
        }
    }

    fn arrived<T>(&mut self, m: T, spun: bool) -> T {
        self.last = Some(Instant::now());
        if spun {
            self.spun += 1;
        } else {
            self.blocked += 1;
        }
        m
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ipc::Bus;
    use furrow_control::msg::PoseMsg;

    #[test]
    fn a_message_due_is_taken_by_polling_and_an_early_one_by_blocking() {
        let prefix = format!("furrow_wakeup_{}_", std::process::id());
        let bus = Bus::new("wake", "t", Some(&prefix)).unwrap();
        let rx = bus.receiver::<PoseMsg>("/pose").unwrap();
        let period = Duration::from_millis(20);
        let mut w = PeriodicWait::new(period, Duration::from_millis(5));
        // A sender thread publishes every 20 ms, then once 15 ms early.
        let p = prefix.clone();
        let sender = std::thread::spawn(move || {
            // iceoryx2 ports stay on their thread: the sender has its own node.
            let bus = Bus::new("wake", "s", Some(&p)).unwrap();
            let tx = bus.sender::<PoseMsg>("/pose").unwrap();
            tx.update_connections().unwrap();
            let t0 = Instant::now();
            for k in 1..=6u32 {
                let at = if k == 6 { 85 } else { 20 * k };
                std::thread::sleep(
                    (t0 + Duration::from_millis(at as u64))
                        .saturating_duration_since(Instant::now()),
                );
                tx.send(&PoseMsg {
                    seq: k as u64,
                    ..Default::default()
                })
                .unwrap();
            }
        });
        let mut seqs = Vec::new();
        while seqs.len() < 6 {
            if let Some(m) = w.wait(&rx, Duration::from_millis(200)).unwrap() {
                seqs.push(m.seq);
            }
        }
        sender.join().unwrap();
        assert_eq!(seqs, [1, 2, 3, 4, 5, 6]);
        // The first has no arrival to predict from (blocked); 2..5 come on time, within the
        // ±5 ms window (polled, unless this machine delays the sender thread by more than
        // 5 ms); the 6th comes 15 ms early and wakes the blocking part.
        assert_eq!(w.spun + w.blocked, 6);
        assert!(w.blocked >= 2, "first and early message block: {w:?}");
        assert!(w.spun >= 1, "on-time messages are polled: {w:?}");
        drop((rx, bus));
        crate::ipc::remove_prefix_files(&prefix);
    }
}
