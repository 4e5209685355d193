//! Work sharing for the step's big passes: the calling thread and the pool's other threads take
//! chunks of the output from one counter until none is left, and the caller then spins (instead
//! of sleeping) for the chunks still running. Rayon's splitting joins made the waiting thread
//! sleep at the end of a pass on this kind of two-core VM, and its wake-up then delayed the next
//! pass (about three context switches a step on the 3 136-particle cavity). Which thread computes
//! a chunk does not change what it computes, so results are the same on any number of threads.

use std::sync::atomic::{AtomicUsize, Ordering};

/// A slice that several threads write in disjoint parts: the chunks of [`for_each_chunk2`], or
/// rows that the caller knows no two tasks share (the neighbour lists' rows, one per particle,
/// written by the task of the particle's cell).
pub struct Parts<'a, T> {
    ptr: *mut T,
    len: usize,
    _slice: std::marker::PhantomData<&'a mut [T]>,
}

// SAFETY: `Parts` hands out only the ranges its users ask for, and they ask for disjoint ones
unsafe impl<T: Send> Sync for Parts<'_, T> {}

impl<'a, T> Parts<'a, T> {
    pub fn new(s: &'a mut [T]) -> Self {
        Parts {
            ptr: s.as_mut_ptr(),
            len: s.len(),
            _slice: std::marker::PhantomData,
        }
    }

    /// The entries in `r`, clamped to the slice.
    ///
    /// # Safety
    /// No other reference to any of these entries may exist while the result is used.
    #[allow(clippy::mut_from_ref)]
    pub unsafe fn range(&self, r: std::ops::Range<usize>) -> &mut [T] {
        let (a, b) = (r.start.min(self.len), r.end.min(self.len));
        std::slice::from_raw_parts_mut(self.ptr.add(a), b.max(a) - a)
    }
}

/// Calls `f(c, chunk c of a, chunk c of b)` for every chunk index c, with chunks of `ca` entries
/// of `a` and `cb` of `b` (both slices must hold the same number of chunks), on the calling
/// thread and the other threads of the current rayon pool.
pub fn for_each_chunk2<A: Send, B: Send>(
    a: &mut [A],
    ca: usize,
    b: &mut [B],
    cb: usize,
    f: impl Fn(usize, &mut [A], &mut [B]) + Sync,
) {
    assert!(ca > 0 && cb > 0);
    let chunks = a.len().div_ceil(ca);
    assert!(b.len().div_ceil(cb) >= chunks || (b.is_empty() && cb == 1));
    let threads = rayon::current_num_threads().min(chunks);
    let (pa, pb) = (Parts::new(a), Parts::new(b));
    let next = AtomicUsize::new(0);
    let done = AtomicUsize::new(0);
    let work = || loop {
        let c = next.fetch_add(1, Ordering::Relaxed);
        if c >= chunks {
            break;
        }
        // SAFETY: chunk c is taken by this thread alone (the counter hands each index out once)
        unsafe {
            f(
                c,
                pa.range(c * ca..(c + 1) * ca),
                pb.range(c * cb..(c + 1) * cb),
            )
        };
        done.fetch_add(1, Ordering::Release);
    };
    if threads <= 1 {
        work();
        return;
    }
    rayon::scope(|s| {
        for _ in 1..threads {
            s.spawn(|_| work());
        }
        work();
        while done.load(Ordering::Acquire) < chunks {
            std::hint::spin_loop();
        }
    });
}

/// As [`for_each_chunk2`] over one slice.
pub fn for_each_chunk<A: Send>(a: &mut [A], ca: usize, f: impl Fn(usize, &mut [A]) + Sync) {
    let mut none: [u8; 0] = [];
    for_each_chunk2(a, ca, &mut none, 1, |c, a, _| f(c, a));
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_chunk_once_on_two_threads() {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap();
        let mut a = vec![0usize; 1001];
        let mut b = vec![0usize; 3 * 101];
        pool.install(|| {
            for_each_chunk2(&mut a, 10, &mut b, 3, |c, a, b| {
                for (k, x) in a.iter_mut().enumerate() {
                    *x += 10 * c + k + 1;
                }
                for x in b.iter_mut() {
                    *x += c + 1;
                }
            })
        });
        assert!(a.iter().enumerate().all(|(i, &x)| x == i + 1));
        assert!(b.iter().enumerate().all(|(i, &x)| x == i / 3 + 1));
        let mut c = vec![1u32; 77];
        pool.install(|| for_each_chunk(&mut c, 8, |_, s| s.iter_mut().for_each(|x| *x *= 3)));
        assert!(c.iter().all(|&x| x == 3));
    }
}
