//! One spare buffer per kind of evaluation-wide rows, kept from one
//! evaluation to the next.
//!
//! A fresh buffer of tens of MB costs a page fault per 4 kB on its first
//! write (some 11 000 for the bounded engine's 44 MB of rows on Union
//! Square, half of their preparation), and `yah eval` runs a dozen
//! evaluations in one process. So a dropped buffer is handed back here and
//! taken by the next evaluation that needs one.

use std::sync::Mutex;

/// A buffer of `T` left by the last evaluation (at most `max_bytes` are
/// kept).
pub(crate) struct Spare<T> {
    buf: Mutex<Vec<T>>,
    max_bytes: usize,
}

impl<T: Copy + Default> Spare<T> {
    /// An empty spare that keeps buffers of at most `max_bytes`.
    pub(crate) const fn new(max_bytes: usize) -> Spare<T> {
        Spare {
            buf: Mutex::new(Vec::new()),
            max_bytes,
        }
    }

    /// A buffer of `len` values, the spare one if there is one. Its old
    /// values stay: the caller writes every one before reading it.
    pub(crate) fn take(&self, len: usize) -> Vec<T> {
        let mut v = std::mem::take(&mut *self.buf.lock().unwrap_or_else(|e| e.into_inner()));
        if v.len() < len {
            v.resize(len, T::default());
        } else {
            v.truncate(len);
        }
        v
    }

    /// Keeps `v` for the next [`Spare::take`] if it fits and is larger than
    /// the spare held.
    pub(crate) fn give(&self, v: &mut Vec<T>) {
        if v.capacity().saturating_mul(std::mem::size_of::<T>()) > self.max_bytes {
            return;
        }
        let mut spare = self.buf.lock().unwrap_or_else(|e| e.into_inner());
        if spare.capacity() < v.capacity() {
            *spare = std::mem::take(v);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_given_buffer_is_taken_again_and_a_large_one_is_not_kept() {
        let spare: Spare<u16> = Spare::new(1 << 10);
        let mut a = spare.take(100);
        assert_eq!(a.len(), 100);
        a[7] = 9;
        let ptr = a.as_ptr();
        spare.give(&mut a);
        assert!(a.is_empty());
        let b = spare.take(50);
        assert_eq!((b.len(), b.as_ptr()), (50, ptr));
        // Over the limit (2 kB of u16): not kept.
        let mut big = vec![0u16; 1024];
        spare.give(&mut big);
        assert_eq!(big.len(), 1024);
        assert_eq!(spare.take(10).capacity(), 10);
    }
}
