//! A global allocator that recycles small blocks per thread, so that a control loop which
//! allocates and frees the same small objects every period never reaches the system heap.
//!
//! Why: iceoryx2 0.10 allocates one small `Rc` (its sample's shared state, under 128 bytes)
//! per `loan_uninit` and frees it on `send`, so every publish would be a `malloc`/`free` pair
//! — a call into glibc with its locks and its occasional `brk`/`mmap`, the non-determinism a
//! real-time loop must not have. Here a block of up to 128 bytes (alignment ≤ 16) freed on a
//! thread goes onto that thread's free list for its size class (16, 32, 64, 128 bytes) and the
//! next allocation of that class on the thread pops it: O(1), no lock, no system call. Larger
//! or more aligned blocks go straight to the system allocator, as do class blocks when the free
//! list is empty (the first periods) or full ([`MAX_FREE`] blocks per class and thread; a
//! thread's list is leaked when the thread ends, at most 240 kB).
//!
//! [`count`] measures, on the calling thread, the allocations asked for and those that reached
//! the system allocator: the loop tests assert the second is 0 (`tests/loop_no_alloc.rs`;
//! the allocator itself is tested in `runtime/tests/recycling_alloc.rs`). [`process_counts`]
//! is the same over every thread of the process since it started, which each process of the
//! stack reports on `/status` for its loop (`tests/process_no_alloc.rs`).

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicU64, Ordering};

/// Block sizes of the classes (bytes).
pub const CLASSES: [usize; 4] = [16, 32, 64, 128];
/// Alignment of every class block.
const ALIGN: usize = 16;
/// Free blocks kept per class and thread.
pub const MAX_FREE: usize = 512;

/// The recycling allocator: `#[global_allocator] static A: Recycling = Recycling;`.
pub struct Recycling;

struct FreeList {
    head: Cell<*mut u8>,
    len: Cell<usize>,
}

impl FreeList {
    const fn empty() -> FreeList {
        FreeList {
            head: Cell::new(std::ptr::null_mut()),
            len: Cell::new(0),
        }
    }

    fn pop(&self) -> Option<*mut u8> {
        let p = self.head.get();
        if p.is_null() {
            return None;
        }
        // SAFETY: every block on the list is a live, 16-aligned class block whose first word
        // holds the next pointer (written by `push`).
        self.head.set(unsafe { *(p as *mut *mut u8) });
        self.len.set(self.len.get() - 1);
        Some(p)
    }

    fn push(&self, p: *mut u8) -> bool {
        if self.len.get() >= MAX_FREE {
            return false;
        }
        // SAFETY: `p` is a class block (≥ 16 bytes, 16-aligned) the caller gave up.
        unsafe { *(p as *mut *mut u8) = self.head.get() };
        self.head.set(p);
        self.len.set(self.len.get() + 1);
        true
    }
}

/// Allocations on this thread while [`count`] runs.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Counts {
    /// Allocations and reallocations asked for.
    pub calls: u64,
    /// Those that reached the system allocator.
    pub system: u64,
}

thread_local! {
    // Const-initialised and without destructors: usable from inside the allocator.
    static FREE: [FreeList; 4] = const {
        [FreeList::empty(), FreeList::empty(), FreeList::empty(), FreeList::empty()]
    };
    static COUNTS: Cell<Option<Counts>> = const { Cell::new(None) };
}

/// Every thread's allocations since the process started: asked for, and reaching the system.
static CALLS: AtomicU64 = AtomicU64::new(0);
static SYSTEM: AtomicU64 = AtomicU64::new(0);

/// The allocations of the whole process so far (every thread), as [`count`] counts them.
pub fn process_counts() -> Counts {
    Counts {
        calls: CALLS.load(Ordering::Relaxed),
        system: SYSTEM.load(Ordering::Relaxed),
    }
}

fn note(system: bool) {
    // Relaxed: counters, read once in a while; no order with anything else is needed.
    CALLS.fetch_add(1, Ordering::Relaxed);
    SYSTEM.fetch_add(system as u64, Ordering::Relaxed);
    let _ = COUNTS.try_with(|c| {
        if let Some(mut n) = c.get() {
            n.calls += 1;
            n.system += system as u64;
            c.set(Some(n));
        }
    });
}

/// The allocations `f` makes on this thread.
pub fn count(f: impl FnOnce()) -> Counts {
    COUNTS.with(|c| c.set(Some(Counts::default())));
    f();
    COUNTS.with(|c| c.take()).unwrap_or_default()
}

fn class_of(l: Layout) -> Option<usize> {
    if l.align() > ALIGN {
        return None;
    }
    CLASSES.iter().position(|&s| l.size() <= s)
}

fn class_layout(c: usize) -> Layout {
    // SAFETY: the class sizes are non-zero multiples of the power-of-two alignment.
    unsafe { Layout::from_size_align_unchecked(CLASSES[c], ALIGN) }
}

unsafe impl GlobalAlloc for Recycling {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        match class_of(l) {
            Some(c) => {
                if let Ok(Some(p)) = FREE.try_with(|f| f[c].pop()) {
                    note(false);
                    return p;
                }
                note(true);
                // SAFETY: a non-zero layout.
                unsafe { System.alloc(class_layout(c)) }
            }
            None => {
                note(true);
                // SAFETY: the caller's layout, as GlobalAlloc requires.
                unsafe { System.alloc(l) }
            }
        }
    }

    unsafe fn alloc_zeroed(&self, l: Layout) -> *mut u8 {
        if class_of(l).is_none() {
            note(true);
            // SAFETY: as `alloc`.
            return unsafe { System.alloc_zeroed(l) };
        }
        // SAFETY: a class block of at least `l.size()` bytes, or null.
        unsafe {
            let p = self.alloc(l);
            if !p.is_null() {
                std::ptr::write_bytes(p, 0, l.size());
            }
            p
        }
    }

    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        match class_of(l) {
            Some(c) => {
                if !FREE.try_with(|f| f[c].push(p)).unwrap_or(false) {
                    // SAFETY: class blocks are always allocated with the class layout.
                    unsafe { System.dealloc(p, class_layout(c)) }
                }
            }
            // SAFETY: allocated by `System` with this layout.
            None => unsafe { System.dealloc(p, l) },
        }
    }

    unsafe fn realloc(&self, p: *mut u8, l: Layout, new_size: usize) -> *mut u8 {
        // SAFETY: GlobalAlloc's contract: `new_size` rounded to `l.align()` does not overflow.
        let new = unsafe { Layout::from_size_align_unchecked(new_size, l.align()) };
        match (class_of(l), class_of(new)) {
            // Still fits its block.
            (Some(a), Some(b)) if a == b => p,
            // Both large: let the system grow it in place where it can.
            (None, None) => {
                note(true);
                // SAFETY: allocated by `System` with `l`.
                unsafe { System.realloc(p, l, new_size) }
            }
            _ => {
                // SAFETY: a fresh block of `new`, the old one's bytes copied, the old one freed.
                unsafe {
                    let q = self.alloc(new);
                    if !q.is_null() {
                        std::ptr::copy_nonoverlapping(p, q, l.size().min(new_size));
                        self.dealloc(p, l);
                    }
                    q
                }
            }
        }
    }
}
