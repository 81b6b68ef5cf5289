//! The virtual scheduler's queue (`VirtualScheduler` in `eica_async/_core/scheduler.py`):
//! entries served in (deadline, insertion) order, an entry put back "first" ahead of the
//! others at its deadline. The deadlines compare as Python's floats do (-0.0 is 0.0); a
//! NaN deadline, which the scheduler never makes, goes after every other.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

struct Entry<T> {
    when: f64,
    seq: i64,
    item: T,
}

impl<T> PartialEq for Entry<T> {
    fn eq(&self, other: &Self) -> bool {
        self.cmp(other) == Ordering::Equal
    }
}

impl<T> Eq for Entry<T> {}

impl<T> PartialOrd for Entry<T> {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

impl<T> Ord for Entry<T> {
    /// Reversed: `BinaryHeap` pops its greatest, and the earliest entry must come first.
    fn cmp(&self, other: &Self) -> Ordering {
        other
            .when
            .total_cmp(&self.when)
            .then(other.seq.cmp(&self.seq))
    }
}

/// A min-queue on (deadline, insertion).
pub struct Agenda<T> {
    heap: BinaryHeap<Entry<T>>,
    /// the last insertion number given at the back (counts up) and at the front (down)
    back: i64,
    front: i64,
}

impl<T> Default for Agenda<T> {
    fn default() -> Self {
        Agenda {
            heap: BinaryHeap::new(),
            back: 0,
            front: 0,
        }
    }
}

impl<T> Agenda<T> {
    /// `when + 0.0` makes -0.0 into 0.0, so the two tie as they do in Python.
    fn key(when: f64) -> f64 {
        when + 0.0
    }

    /// Queue `item` at `when`, after everything already queued at `when`.
    pub fn push(&mut self, when: f64, item: T) {
        self.back += 1;
        let seq = self.back;
        self.heap.push(Entry {
            when: Self::key(when),
            seq,
            item,
        });
    }

    /// Queue `item` at `when`, before everything already queued at `when`.
    pub fn push_first(&mut self, when: f64, item: T) {
        self.front -= 1;
        let seq = self.front;
        self.heap.push(Entry {
            when: Self::key(when),
            seq,
            item,
        });
    }

    /// The earliest entry, taken off the queue.
    pub fn pop(&mut self) -> Option<(f64, T)> {
        self.heap.pop().map(|e| (e.when, e.item))
    }

    pub fn len(&self) -> usize {
        self.heap.len()
    }

    pub fn is_empty(&self) -> bool {
        self.heap.is_empty()
    }

    /// Every queued item, in no particular order.
    pub fn items(&self) -> impl Iterator<Item = &T> {
        self.heap.iter().map(|e| &e.item)
    }

    pub fn clear(&mut self) {
        self.heap.clear();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn drain(q: &mut Agenda<u32>) -> Vec<(f64, u32)> {
        std::iter::from_fn(|| q.pop()).collect()
    }

    #[test]
    fn deadline_then_insertion_order() {
        let mut q = Agenda::default();
        q.push(2.0, 1);
        q.push(1.0, 2);
        q.push(2.0, 3);
        q.push(1.0, 4);
        q.push_first(2.0, 5);
        assert_eq!(q.len(), 5);
        assert_eq!(
            drain(&mut q),
            vec![(1.0, 2), (1.0, 4), (2.0, 5), (2.0, 1), (2.0, 3)]
        );
        assert!(q.is_empty());
    }

    #[test]
    fn the_latest_put_first_goes_first() {
        let mut q = Agenda::default();
        q.push(1.0, 1);
        q.push_first(1.0, 2);
        q.push_first(1.0, 3);
        assert_eq!(drain(&mut q), vec![(1.0, 3), (1.0, 2), (1.0, 1)]);
    }

    #[test]
    fn negative_zero_ties_with_zero_and_nan_goes_last() {
        let mut q = Agenda::default();
        q.push(f64::NAN, 1);
        q.push(0.0, 2);
        q.push(-0.0, 3);
        q.push(f64::INFINITY, 4);
        q.push(f64::NEG_INFINITY, 5);
        let order: Vec<u32> = drain(&mut q).into_iter().map(|(_, i)| i).collect();
        assert_eq!(order, vec![5, 2, 3, 4, 1]);
    }

    #[test]
    fn empty_pops_nothing() {
        let mut q: Agenda<u32> = Agenda::default();
        assert!(q.pop().is_none());
        q.push(1.0, 1);
        q.clear();
        assert!(q.pop().is_none());
    }
}
