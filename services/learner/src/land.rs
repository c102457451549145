//! The learner of Setup II, pure: a finished landing goal's frames become the samples
//! (r[i−1], r[i], θ[i−1], θ̇[i−1], θ̈[i−1]) → θ̈d[i], one per tick on which both constraints
//! could be fitted, and the network is retrained on the newest samples.
//!
//! θ̈d[i], the command held over tick i, is read as the acceleration the plant reports at the
//! tick's end (its drive tracks the command), so the learner needs nothing but the frames.
//! Frames are taken as [`landing_view`] sees them: a disc cut by the image border is seen
//! through its edge circle, and a frame with no view gives no sample.

use gannet_neural::{land::landing_view, train, BinAxis, Bins, Land, Mlp, Sample, TrainConfig};
use gannet_schema::{Observation, Xi};

#[derive(Debug, Clone)]
pub struct LandLearnerConfig {
    pub land: Land,
    pub hidden: usize,
    /// The hypercube over the samples' inputs (the constraint now, the context joints): one
    /// sample a bin, the newest.
    pub bins: Vec<BinAxis>,
    /// Samples kept (the least recently filled bin goes first).
    pub max_samples: usize,
    pub train: TrainConfig,
    pub seed: u64,
}

/// The landing learner. Its samples live in bins it is handed (the learner service keeps
/// them in its saved state, so a restarted learner goes on with them).
#[derive(Debug)]
pub struct LandLearner {
    pub cfg: LandLearnerConfig,
    net: Option<Mlp>,
    pub retrains: u64,
}

impl LandLearner {
    pub fn new(cfg: LandLearnerConfig) -> Self {
        Self {
            cfg,
            net: None,
            retrains: 0,
        }
    }

    /// Empty bins of this learner's layout.
    pub fn new_bins(&self) -> Bins {
        Bins::with_capacity(self.cfg.bins.clone(), self.cfg.max_samples)
    }

    /// Whether `bins` are of this learner's layout (a saved state may be another's).
    pub fn fits(&self, bins: &Bins) -> bool {
        bins.axes == self.cfg.bins
    }

    /// Goes on from `net` (a restarted learner's weights).
    pub fn resume(&mut self, net: Mlp) {
        self.net = Some(net);
    }

    /// The samples of one goal's frames (in order), landing at `tau_d`.
    pub fn samples_of(&self, frames: &[Observation], tau_d: f64) -> Vec<(Vec<f64>, Vec<f64>)> {
        let land = &self.cfg.land;
        let mut seen: Vec<(f64, Xi)> = Vec::with_capacity(frames.len());
        let mut r: Vec<Option<[f64; 3]>> = Vec::with_capacity(frames.len());
        for o in frames {
            r.push(landing_view(o).and_then(|xi| {
                seen.push((o.sim_time_s, xi));
                land.constraint(&seen, tau_d)
            }));
        }
        (1..frames.len())
            .filter_map(|i| {
                let (a, b) = (r[i - 1]?, r[i]?);
                let prev = &frames[i - 1];
                Some((
                    land.input(&a, &b, tau_d - prev.sim_time_s, prev),
                    land.target(&frames[i]),
                ))
            })
            .collect()
    }

    /// Puts a finished goal's samples into `bins` and retrains on all they hold; returns the
    /// new network.
    pub fn learn(
        &mut self,
        bins: &mut Bins,
        goal: u32,
        frames: &[Observation],
        tau_d: f64,
    ) -> Option<&Mlp> {
        for (input, output) in self.samples_of(frames, tau_d) {
            let key = input.clone();
            bins.insert(
                &key,
                Sample {
                    input,
                    output,
                    goal,
                },
            );
        }
        if bins.is_empty() {
            return self.net.as_ref();
        }
        let (ins, outs): (Vec<Vec<f64>>, Vec<Vec<f64>>) = bins
            .samples()
            .map(|s| (s.input.clone(), s.output.clone()))
            .unzip();
        let land = &self.cfg.land;
        let mut net = match self.net.take() {
            Some(n) => n,
            None => Mlp::new(
                &[land.inputs(), self.cfg.hidden, land.outputs()],
                self.cfg.seed,
            )
            .expect("layer sizes are positive"),
        };
        net.fit_normalisation(&ins, &outs);
        let x = net.normalise_inputs(&ins);
        let t = net.normalise_outputs(&outs);
        train(&mut net, &x, &t, &self.cfg.train);
        self.retrains += 1;
        self.net = Some(net);
        self.net.as_ref()
    }
}
