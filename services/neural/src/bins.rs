//! The hypercube of bins: along each binned input dimension d a partition into b[d] parts;
//! a sample lands in the bin its inputs pick, one sample per bin, a newer one replacing the
//! older. Values outside an axis's range fall into its end bins.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

/// One binned dimension: input `input` of the sample, `parts` equal parts of [lo, hi]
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
    fn index(&self, v: f64) -> u64 {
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
    cells: BTreeMap<u64, Sample>,
    inserted: u64,
}

impl Bins {
    pub fn new(axes: Vec<BinAxis>) -> Self {
        Self {
            axes,
            cells: BTreeMap::new(),
            inserted: 0,
        }
    }

    /// The bin of an input vector.
    pub fn cell(&self, input: &[f64]) -> u64 {
        self.axes.iter().fold(0u64, |acc, a| {
            acc * a.parts as u64 + a.index(input.get(a.input).copied().unwrap_or(0.0))
        })
    }

    /// Puts `s` in its bin, replacing what was there. Returns true if the bin was empty.
    pub fn insert(&mut self, s: Sample) -> bool {
        self.inserted += 1;
        self.cells.insert(self.cell(&s.input), s).is_none()
    }

    pub fn len(&self) -> usize {
        self.cells.len()
    }
    pub fn is_empty(&self) -> bool {
        self.cells.is_empty()
    }
    /// Samples ever offered, kept or not.
    pub fn inserted(&self) -> u64 {
        self.inserted
    }
    /// The kept samples, in bin order (deterministic).
    pub fn samples(&self) -> impl Iterator<Item = &Sample> {
        self.cells.values()
    }
    /// Drops every sample of goals before `goal`.
    pub fn forget_before(&mut self, goal: u32) {
        self.cells.retain(|_, s| s.goal >= goal);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn s(x: f64, y: f64, out: f64) -> Sample {
        Sample {
            input: vec![x, y],
            output: vec![out],
            goal: 0,
        }
    }

    #[test]
    fn one_sample_per_bin_newest_wins() {
        let mut b = Bins::new(vec![
            BinAxis { input: 0, lo: 0.0, hi: 1.0, parts: 2, log: false },
            BinAxis { input: 1, lo: 1.0, hi: 100.0, parts: 2, log: true },
        ]);
        assert!(b.insert(s(0.1, 2.0, 1.0)));
        assert!(!b.insert(s(0.2, 3.0, 2.0))); // same bin: replaces
        assert!(b.insert(s(0.9, 3.0, 3.0)));
        assert!(b.insert(s(0.1, 50.0, 4.0))); // log axis: 50 is in the upper half
        assert!(!b.insert(s(-5.0, 1e9, 5.0))); // clamped into the end bins: (0, 1)
        assert_eq!(b.len(), 3);
        let outs: Vec<f64> = b.samples().map(|s| s.output[0]).collect();
        assert_eq!(outs, vec![2.0, 5.0, 3.0]);
        assert_eq!(b.inserted(), 5);
    }
}
