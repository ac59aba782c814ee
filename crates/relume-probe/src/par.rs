//! Loops over pixels, normals and texels: rayon's parallel iterators under the `parallel`
//! feature, and the same method names on std's serial iterators without it. Every loop in relume
//! writes disjoint outputs or collects in order, and sums in fixed chunks, so both builds give
//! bit-identical results. Crates built on this one import [`prelude`] instead of rayon's.

/// `par_iter`, `par_iter_mut`, `par_chunks`, `par_chunks_mut`, `into_par_iter`, `with_min_len` and
/// `flat_map_iter`, parallel or serial.
pub mod prelude {
    #[cfg(feature = "parallel")]
    pub use rayon::prelude::*;

    #[cfg(not(feature = "parallel"))]
    pub use super::serial::{IntoParallelIterator, ParallelIteratorSerial, ParallelSliceSerial};
}

/// Runs `a` and `b`, side by side under `parallel`, one after the other without it.
pub fn join<A: Send, B: Send>(a: impl FnOnce() -> A + Send, b: impl FnOnce() -> B + Send) -> (A, B) {
    #[cfg(feature = "parallel")]
    return rayon::join(a, b);
    #[cfg(not(feature = "parallel"))]
    (a(), b())
}

#[cfg(not(feature = "parallel"))]
mod serial {
    /// `into_par_iter` as `into_iter`.
    pub trait IntoParallelIterator: IntoIterator + Sized {
        /// The serial iterator.
        fn into_par_iter(self) -> Self::IntoIter {
            self.into_iter()
        }
    }

    impl<T: IntoIterator> IntoParallelIterator for T {}

    /// Slices' parallel methods as their serial ones.
    pub trait ParallelSliceSerial<T> {
        /// `iter`.
        fn par_iter(&self) -> std::slice::Iter<'_, T>;
        /// `iter_mut`.
        fn par_iter_mut(&mut self) -> std::slice::IterMut<'_, T>;
        /// `chunks_mut`.
        fn par_chunks_mut(&mut self, size: usize) -> std::slice::ChunksMut<'_, T>;
        /// `chunks`.
        fn par_chunks(&self, size: usize) -> std::slice::Chunks<'_, T>;
    }

    impl<T> ParallelSliceSerial<T> for [T] {
        fn par_iter(&self) -> std::slice::Iter<'_, T> {
            self.iter()
        }
        fn par_iter_mut(&mut self) -> std::slice::IterMut<'_, T> {
            self.iter_mut()
        }
        fn par_chunks_mut(&mut self, size: usize) -> std::slice::ChunksMut<'_, T> {
            self.chunks_mut(size)
        }
        fn par_chunks(&self, size: usize) -> std::slice::Chunks<'_, T> {
            self.chunks(size)
        }
    }

    /// Rayon's scheduling hints and adaptors that std does not have.
    pub trait ParallelIteratorSerial: Iterator + Sized {
        /// No scheduling to hint.
        fn with_min_len(self, _min: usize) -> Self {
            self
        }
        /// `flat_map`.
        fn flat_map_iter<U: IntoIterator, F: FnMut(Self::Item) -> U>(
            self,
            f: F,
        ) -> std::iter::FlatMap<Self, U, F> {
            self.flat_map(f)
        }
    }

    impl<I: Iterator> ParallelIteratorSerial for I {}
}
