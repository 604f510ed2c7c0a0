//! A single-slot sequence lock: one thread publishes a small record of words, another reads
//! the newest complete copy without ever blocking on the writer.
//!
//! The control loop reads what the GPS reader thread counts every period. With a mutex a
//! reader thread preempted while holding it stalls the loop (priority inversion). Here the
//! writer makes the sequence odd, stores the words, and makes it even again; a reader takes a
//! copy between two equal, even sequence values. Every access is atomic, so a torn copy is
//! detected rather than undefined behaviour. A reader that meets a write in progress retries a
//! bounded number of times and then reports `None`: it keeps its previous copy instead of
//! waiting for a writer that may not run again soon.

use std::sync::atomic::{fence, AtomicU64, Ordering};

/// Reads tried before a write in progress is given up on.
const READ_TRIES: usize = 64;

/// `N` words published by one writer.
#[derive(Debug)]
pub struct SeqCell<const N: usize> {
    seq: AtomicU64,
    words: [AtomicU64; N],
}

impl<const N: usize> Default for SeqCell<N> {
    fn default() -> Self {
        SeqCell {
            seq: AtomicU64::new(0),
            words: std::array::from_fn(|_| AtomicU64::new(0)),
        }
    }
}

impl<const N: usize> SeqCell<N> {
    /// Publishes `words`. One writer only: two concurrent writers could interleave.
    pub fn write(&self, words: [u64; N]) {
        let s = self.seq.load(Ordering::Relaxed);
        self.seq.store(s.wrapping_add(1), Ordering::Relaxed);
        // The odd sequence is visible before any word changes.
        fence(Ordering::Release);
        for (w, v) in self.words.iter().zip(words) {
            w.store(v, Ordering::Relaxed);
        }
        self.seq.store(s.wrapping_add(2), Ordering::Release);
    }

    /// The newest complete copy, or `None` if every try met a write in progress.
    ///
    /// ```
    /// use furrow_hw_io::seqlock::SeqCell;
    /// let c = SeqCell::<2>::default();
    /// c.write([3, 4]);
    /// assert_eq!(c.read(), Some([3, 4]));
    /// ```
    pub fn read(&self) -> Option<[u64; N]> {
        for _ in 0..READ_TRIES {
            let before = self.seq.load(Ordering::Acquire);
            if before % 2 == 1 {
                std::hint::spin_loop();
                continue;
            }
            let words = std::array::from_fn(|i| self.words[i].load(Ordering::Relaxed));
            // The words are read before the sequence is read again.
            fence(Ordering::Acquire);
            if self.seq.load(Ordering::Relaxed) == before {
                return Some(words);
            }
        }
        None
    }

    /// Leaves the cell as a writer stopped in the middle of a write would (tests only).
    #[cfg(test)]
    fn begin_write(&self) {
        self.seq.fetch_add(1, Ordering::Relaxed);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Arc;

    /// A writer publishing `[k; 8]` for k = 1..=200 000 while a reader reads: every copy the
    /// reader gets is whole (all words equal) and never older than the one before.
    #[test]
    fn copies_are_whole_and_in_order() {
        let cell = Arc::new(SeqCell::<8>::default());
        let w = {
            let cell = Arc::clone(&cell);
            std::thread::spawn(move || {
                for k in 1..=200_000u64 {
                    cell.write([k; 8]);
                }
            })
        };
        let mut last = 0u64;
        while last < 200_000 {
            if let Some(c) = cell.read() {
                assert!(c.iter().all(|&x| x == c[0]), "torn copy {c:?}");
                assert!(c[0] >= last, "{} after {last}", c[0]);
                last = c[0];
            }
        }
        w.join().unwrap();
    }

    /// A writer stopped mid-write (preempted) does not block the reader: it is told after a
    /// bounded number of tries, and reads again once the write completes.
    #[test]
    fn a_stalled_writer_never_blocks_the_reader() {
        let cell = SeqCell::<2>::default();
        cell.write([1, 2]);
        cell.begin_write();
        assert_eq!(cell.read(), None);
        // The stalled writer resumes and completes (its words were not changed yet).
        cell.seq.fetch_add(1, Ordering::Release);
        assert_eq!(cell.read(), Some([1, 2]));
        cell.write([5, 6]);
        assert_eq!(cell.read(), Some([5, 6]));
    }
}
