//! The recycling allocator as the global allocator: small blocks come back from the thread's
//! free list without a system call, contents survive every path (class to class, class to
//! large, realloc in place, frees on another thread), and large blocks always go to the system.

use furrow_runtime::recycling_alloc::{count, Recycling, CLASSES, MAX_FREE};
use std::hint::black_box;

#[global_allocator]
static GLOBAL: Recycling = Recycling;

#[test]
fn a_freed_small_block_is_reused_without_the_system() {
    drop(black_box(Box::new([7u8; 48])));
    let n = count(|| {
        for _ in 0..1000 {
            drop(black_box(Box::new([7u8; 48])));
        }
    });
    assert_eq!((n.calls, n.system), (1000, 0));
    // A block of every class size, and at the boundaries.
    for s in CLASSES.iter().flat_map(|&c| [c - 1, c]) {
        drop(black_box(vec![1u8; s]));
        let n = count(|| drop(black_box(vec![1u8; s])));
        assert_eq!((n.calls, n.system), (1, 0), "size {s}");
    }
}

#[test]
fn large_or_overaligned_blocks_always_reach_the_system() {
    let n = count(|| {
        for _ in 0..10 {
            drop(black_box(vec![0u8; 129]));
        }
    });
    assert_eq!((n.calls, n.system), (10, 10));
    #[repr(align(32))]
    struct A32([u8; 32]);
    let n = count(|| {
        let b = black_box(Box::new(A32([0; 32])));
        black_box(b.0[0]);
    });
    assert_eq!(n.system, 1);
}

#[test]
fn contents_survive_growth_shrink_and_cross_thread_frees() {
    // A vector grown byte by byte passes through every class, then into large blocks (realloc
    // by copy at each class change, in place within a class, System.realloc once large).
    let mut v: Vec<u8> = Vec::new();
    for i in 0..4000u32 {
        v.push((i % 251) as u8);
        if i % 97 == 0 {
            assert!(v
                .iter()
                .enumerate()
                .all(|(j, &b)| b == (j as u32 % 251) as u8));
        }
    }
    v.truncate(40);
    v.shrink_to_fit();
    assert!(v
        .iter()
        .enumerate()
        .all(|(j, &b)| b == (j as u32 % 251) as u8));
    // Blocks allocated here and freed on another thread go to that thread's list; both keep
    // working, and a full list hands blocks back to the system.
    let boxes: Vec<Box<[u64; 4]>> = (0..2 * MAX_FREE as u64).map(|i| Box::new([i; 4])).collect();
    let t = std::thread::spawn(move || {
        for (i, b) in boxes.into_iter().enumerate() {
            assert_eq!(*b, [i as u64; 4]);
        }
        let n = count(|| {
            let again: Vec<Box<[u64; 4]>> =
                (0..MAX_FREE as u64).map(|i| Box::new([i; 4])).collect();
            assert!(again.iter().enumerate().all(|(i, b)| **b == [i as u64; 4]));
        });
        // The boxes came from the list; only the Vec holding them is large.
        assert_eq!(n.system, 1, "{n:?}");
    });
    t.join().unwrap();
    let strings: Vec<String> = (0..300).map(|i| format!("row {i} of the field")).collect();
    assert!(strings
        .iter()
        .enumerate()
        .all(|(i, s)| *s == format!("row {i} of the field")));
}
