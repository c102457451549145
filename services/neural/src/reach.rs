//! Setup I's representation (learning by interpolation): the network
//! N'(ξ[j], ξ[k], θ[j]) → θ[k] − θ[j], fed as (ξ[j], ξ[k] − ξ[j], θ[j]), with ξ a blob's centroid and area and θ[j] the context
//! joints. The learner builds samples with it, the controller evaluates it with ξ[k] = ξd;
//! sharing one definition keeps the two in step.

use serde::{Deserialize, Serialize};

use gannet_schema::Xi;

use crate::bins::BinAxis;

/// How the network sees the area input.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum AreaFeature {
    /// ξA as measured, pixels (the paper).
    Raw,
    /// 1/√ξA, which grows linearly with the distance to a flat object.
    InvSqrt,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Reach {
    pub area: AreaFeature,
    /// Indices (into the joint vector) of the joints the network moves.
    pub hand: Vec<usize>,
    /// Indices of the joints the network sees as context.
    pub context: Vec<usize>,
}

impl Reach {
    pub fn inputs(&self) -> usize {
        6 + self.context.len()
    }
    pub fn outputs(&self) -> usize {
        self.hand.len()
    }

    /// The features of ξ the network sees: (ξx, ξy, area feature).
    pub fn xi(&self, xi: &Xi) -> [f64; 3] {
        let a = match self.area {
            AreaFeature::Raw => xi.area_px,
            AreaFeature::InvSqrt => 1.0 / xi.area_px.max(1.0).sqrt(),
        };
        [xi.x_px, xi.y_px, a]
    }

    fn unfeature(&self, f: [f64; 3]) -> Xi {
        let area_px = match self.area {
            AreaFeature::Raw => f[2],
            AreaFeature::InvSqrt => 1.0 / (f[2] * f[2]).max(1e-12),
        };
        Xi {
            x_px: f[0],
            y_px: f[1],
            area_px,
        }
    }

    /// The intermediate setpoint: `to` if every feature is within `limit` of `from`, else the
    /// point on the way there (in feature space) where the first feature reaches its limit.
    pub fn toward(&self, from: &Xi, to: &Xi, limit: &[f64]) -> Xi {
        let (a, b) = (self.xi(from), self.xi(to));
        let s = (0..3)
            .map(|i| {
                let d = (b[i] - a[i]).abs();
                match limit.get(i) {
                    Some(&l) if d > l && l > 0.0 => l / d,
                    _ => 1.0,
                }
            })
            .fold(1.0, f64::min);
        if s >= 1.0 {
            return *to;
        }
        self.unfeature([0, 1, 2].map(|i| a[i] + s * (b[i] - a[i])))
    }

    /// Network input for a move from `from` (seen at `joints`) to `to`.
    pub fn input(&self, from: &Xi, to: &Xi, joints: &[f64]) -> Vec<f64> {
        let mut v = Vec::with_capacity(self.inputs());
        let (a, b) = (self.xi(from), self.xi(to));
        v.extend(a);
        // The wanted change rather than the wanted end: the same information, but small
        // corrections stay small inputs after normalisation.
        v.extend([b[0] - a[0], b[1] - a[1], b[2] - a[2]]);
        v.extend(
            self.context
                .iter()
                .map(|&i| joints.get(i).copied().unwrap_or(0.0)),
        );
        v
    }

    /// `input` as seen through a camera turned by `deg` degrees about its axis: the image
    /// position and the asked move of ξ turned about the image centre (counter-clockwise in
    /// image coordinates positive), the area and the joints as they were.
    pub fn turned(&self, input: &[f64], deg: f64) -> Vec<f64> {
        let (s, c) = deg.to_radians().sin_cos();
        let mut v = input.to_vec();
        for i in [0, 3] {
            if let (Some(&x), Some(&y)) = (input.get(i), input.get(i + 1)) {
                v[i] = c * x - s * y;
                v[i + 1] = s * x + c * y;
            }
        }
        v
    }

    /// Indices of the network inputs that hold the asked change of ξ.
    pub fn change_inputs(&self) -> Vec<usize> {
        vec![3, 4, 5]
    }

    /// Network target: the hand-joint rotation from `from` to `to`.
    pub fn delta(&self, from: &[f64], to: &[f64]) -> Vec<f64> {
        self.hand
            .iter()
            .map(|&i| to.get(i).copied().unwrap_or(0.0) - from.get(i).copied().unwrap_or(0.0))
            .collect()
    }

    /// The key the bins see for a sample starting at `from`, seen at `joints`:
    /// (ξx, ξy, ξA, context joints...).
    pub fn bin_key(&self, from: &Xi, joints: &[f64]) -> Vec<f64> {
        let mut v = vec![from.x_px, from.y_px, from.area_px];
        v.extend(
            self.context
                .iter()
                .map(|&i| joints.get(i).copied().unwrap_or(0.0)),
        );
        v
    }

    /// The paper's hypercube over ξ and the context joints: `parts_xi` parts along ξx and
    /// ξy (over the image), `parts_area` along ln ξA (20 px up to half the image), and
    /// `parts_joint` along each context joint over its range.
    pub fn default_bins(
        &self,
        width: u32,
        height: u32,
        joint_ranges: &[(f64, f64)],
        parts_xi: u32,
        parts_area: u32,
        parts_joint: u32,
    ) -> Vec<BinAxis> {
        let (w, h) = (width as f64 / 2.0, height as f64 / 2.0);
        let mut axes = vec![
            BinAxis {
                input: 0,
                lo: -w,
                hi: w,
                parts: parts_xi,
                log: false,
            },
            BinAxis {
                input: 1,
                lo: -h,
                hi: h,
                parts: parts_xi,
                log: false,
            },
            BinAxis {
                input: 2,
                lo: 20.0,
                hi: (width as f64 * height as f64 / 2.0).max(40.0),
                parts: parts_area,
                log: true,
            },
        ];
        for (k, &(lo, hi)) in joint_ranges.iter().enumerate() {
            axes.push(BinAxis {
                input: 3 + k,
                lo,
                hi,
                parts: parts_joint,
                log: false,
            });
        }
        axes
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn toward_stops_at_the_first_limit_and_keeps_the_direction() {
        let r = Reach {
            area: AreaFeature::InvSqrt,
            hand: vec![0, 1, 2],
            context: vec![],
        };
        let from = Xi {
            x_px: 40.0,
            y_px: -20.0,
            area_px: 400.0,
        };
        let to = Xi {
            x_px: 0.0,
            y_px: 0.0,
            area_px: 1600.0,
        };
        assert_eq!(r.toward(&from, &to, &[100.0, 100.0, 1.0]), to);
        let mid = r.toward(&from, &to, &[10.0, 100.0, 1.0]);
        assert!((mid.x_px - 30.0).abs() < 1e-12 && (mid.y_px + 15.0).abs() < 1e-12);
        // A quarter of the way from 1/20 to 1/40 in 1/sqrt(area).
        let f = 0.05 + 0.25 * (0.025 - 0.05);
        assert!((mid.area_px - 1.0 / (f * f)).abs() < 1e-9);
    }
}
