//! The hypercube of bins: along each binned input dimension d a partition into b[d] parts;
//! a sample lands in the bin its inputs pick, one sample per bin, a newer one replacing the
//! older. Values outside an axis's range fall into its end bins.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

/// One binned dimension: entry `input` of the sample's bin key, `parts` equal parts of [lo, hi]
/// (of ln(value) when `log`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BinAxis {
    pub input: usize,
    pub lo: f64,
    pub hi: f64,
    pub parts: u32,
    pub log: bool,
}

impl BinAxis {
    /// The part of the axis `v` falls in.
    pub fn index(&self, v: f64) -> u64 {
        let (v, lo, hi) = if self.log {
            (v.max(1e-300).ln(), self.lo.ln(), self.hi.ln())
        } else {
            (v, self.lo, self.hi)
        };
        let f = ((v - lo) / (hi - lo) * self.parts as f64).floor();
        if f.is_nan() {
            return 0;
        }
        f.clamp(0.0, self.parts as f64 - 1.0) as u64
    }
}

/// A learning sample: network input and target output.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Sample {
    pub input: Vec<f64>,
    pub output: Vec<f64>,
    /// The goal the sample came from.
    pub goal: u32,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Bins {
    pub axes: Vec<BinAxis>,
    /// At most this many samples are kept; past it the least recently filled bin is emptied.
    pub capacity: usize,
    /// Bin → (insertion stamp, sample).
    cells: BTreeMap<u64, (u64, Sample)>,
    /// Insertion stamp → bin, oldest first.
    order: BTreeMap<u64, u64>,
    inserted: u64,
}

impl Bins {
    pub fn new(axes: Vec<BinAxis>) -> Self {
        Self::with_capacity(axes, usize::MAX)
    }

    pub fn with_capacity(axes: Vec<BinAxis>, capacity: usize) -> Self {
        Self {
            axes,
            capacity: capacity.max(1),
            cells: BTreeMap::new(),
            order: BTreeMap::new(),
            inserted: 0,
        }
    }

    /// The bin of a key vector.
    pub fn cell(&self, key: &[f64]) -> u64 {
        self.axes.iter().fold(0u64, |acc, a| {
            acc * a.parts as u64 + a.index(key.get(a.input).copied().unwrap_or(0.0))
        })
    }

    /// Puts `s` in the bin of `key`, replacing what was there. Returns true if the bin was
    /// empty.
    pub fn insert(&mut self, key: &[f64], s: Sample) -> bool {
        self.inserted += 1;
        let stamp = self.inserted;
        let cell = self.cell(key);
        let fresh = match self.cells.insert(cell, (stamp, s)) {
            Some((old, _)) => {
                self.order.remove(&old);
                false
            }
            None => true,
        };
        self.order.insert(stamp, cell);
        while self.cells.len() > self.capacity {
            let Some((_, oldest)) = self.order.pop_first() else {
                break;
            };
            self.cells.remove(&oldest);
        }
        fresh
    }

    pub fn len(&self) -> usize {
        self.cells.len()
    }
    pub fn is_empty(&self) -> bool {
        self.cells.is_empty()
    }
    /// Empties every bin holding a sample of a goal before `goal`.
    pub fn retain_goals_from(&mut self, goal: u32) {
        self.cells.retain(|_, (_, s)| s.goal >= goal);
        let cells = &self.cells;
        self.order.retain(|_, cell| cells.contains_key(cell));
    }
    /// Samples ever offered, kept or not.
    pub fn inserted(&self) -> u64 {
        self.inserted
    }
    /// The kept samples, in bin order (deterministic).
    pub fn samples(&self) -> impl Iterator<Item = &Sample> + Clone {
        self.cells.values().map(|(_, s)| s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn s(x: f64, y: f64, out: f64) -> (Vec<f64>, Sample) {
        let s = Sample {
            input: vec![x, y],
            output: vec![out],
            goal: 0,
        };
        (vec![x, y], s)
    }

    #[test]
    fn one_sample_per_bin_newest_wins() {
        let mut b = Bins::new(vec![
            BinAxis {
                input: 0,
                lo: 0.0,
                hi: 1.0,
                parts: 2,
                log: false,
            },
            BinAxis {
                input: 1,
                lo: 1.0,
                hi: 100.0,
                parts: 2,
                log: true,
            },
        ]);
        assert!({
            let (k, v) = s(0.1, 2.0, 1.0);
            b.insert(&k, v)
        });
        assert!(!{
            let (k, v) = s(0.2, 3.0, 2.0);
            b.insert(&k, v)
        }); // same bin: replaces
        assert!({
            let (k, v) = s(0.9, 3.0, 3.0);
            b.insert(&k, v)
        });
        assert!({
            let (k, v) = s(0.1, 50.0, 4.0);
            b.insert(&k, v)
        }); // log axis: 50 is in the upper half
        assert!(!{
            let (k, v) = s(-5.0, 1e9, 5.0);
            b.insert(&k, v)
        }); // clamped into the end bins: (0, 1)
        assert_eq!(b.len(), 3);
        let outs: Vec<f64> = b.samples().map(|s| s.output[0]).collect();
        assert_eq!(outs, vec![2.0, 5.0, 3.0]);
        assert_eq!(b.inserted(), 5);
    }

    #[test]
    fn past_capacity_the_least_recently_filled_bin_goes() {
        let axis = BinAxis {
            input: 0,
            lo: 0.0,
            hi: 10.0,
            parts: 10,
            log: false,
        };
        let mut b = Bins::with_capacity(vec![axis], 3);
        for x in [0.5, 1.5, 2.5] {
            let (k, v) = s(x, 0.0, x);
            b.insert(&k, v);
        }
        // Refill bin 0: now bin 1 is the least recently filled.
        let (k, v) = s(0.6, 0.0, 0.6);
        b.insert(&k, v);
        let (k, v) = s(3.5, 0.0, 3.5);
        b.insert(&k, v);
        let outs: Vec<f64> = b.samples().map(|s| s.output[0]).collect();
        assert_eq!(outs, vec![0.6, 2.5, 3.5]);
    }

    #[test]
    fn forgetting_old_goals_keeps_the_rest_in_order() {
        let axis = BinAxis {
            input: 0,
            lo: 0.0,
            hi: 10.0,
            parts: 10,
            log: false,
        };
        let mut b = Bins::with_capacity(vec![axis], 2);
        for (x, goal) in [(0.5, 1), (1.5, 2), (2.5, 3)] {
            let (k, mut v) = s(x, 0.0, x);
            v.goal = goal;
            b.insert(&k, v);
        }
        b.retain_goals_from(3);
        assert_eq!(b.len(), 1);
        let (k, v) = s(4.5, 0.0, 4.5);
        b.insert(&k, v);
        let (k, v) = s(5.5, 0.0, 5.5);
        b.insert(&k, v); // capacity 2: the goal-3 sample goes
        let outs: Vec<f64> = b.samples().map(|s| s.output[0]).collect();
        assert_eq!(outs, vec![4.5, 5.5]);
    }
}
