//! Joint dynamics: each joint is a unit inertia with viscous and Coulomb friction, driven by a
//! PID position controller (derivative on the measurement, clamped integral), integrated with
//! semi-implicit Euler at [`SUBSTEP_S`]. The URDF's position and velocity limits hold.

use serde::Deserialize;

/// Integration step.
pub const SUBSTEP_S: f64 = 0.001;

/// Gains shared by every joint (normalised to a unit inertia).
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct JointGains {
    /// Closed-loop natural frequency of the position loop.
    pub natural_freq_rad_s: f64,
    pub damping_ratio: f64,
    /// Ki = Kp × integral_rate.
    pub integral_rate_per_s: f64,
    /// Viscous friction per unit velocity.
    pub viscous: f64,
    /// Coulomb friction (torque per unit inertia).
    pub coulomb: f64,
}

impl Default for JointGains {
    fn default() -> Self {
        Self {
            natural_freq_rad_s: 14.0,
            damping_ratio: 1.0,
            integral_rate_per_s: 8.0,
            viscous: 0.5,
            coulomb: 0.01,
        }
    }
}

/// Position, velocity and integrator of one joint.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize, Deserialize)]
pub struct JointState {
    pub q: f64,
    pub qd: f64,
    pub qdd: f64,
    pub integral: f64,
}

/// Limits of one joint.
#[derive(Debug, Clone, Copy)]
pub struct Limits {
    pub lower: f64,
    pub upper: f64,
    pub velocity: f64,
}

impl JointState {
    pub fn at(q: f64) -> Self {
        Self {
            q,
            ..Self::default()
        }
    }

    /// Advances one substep towards `setpoint`.
    pub fn step(&mut self, g: &JointGains, setpoint: f64, lim: &Limits) {
        let wn = g.natural_freq_rad_s;
        let kp = wn * wn;
        let kd = (2.0 * g.damping_ratio * wn - g.viscous).max(0.0);
        let ki = kp * g.integral_rate_per_s;
        let e = setpoint - self.q;
        self.integral += e * SUBSTEP_S;
        if ki > 0.0 {
            let cap = 4.0 * g.coulomb.max(1e-3) / ki;
            self.integral = self.integral.clamp(-cap, cap);
        }
        let torque = kp * e + ki * self.integral - kd * self.qd;
        let friction = g.viscous * self.qd + g.coulomb * (self.qd / 1e-3).tanh();
        self.integrate(torque - friction, lim);
    }

    /// Semi-implicit Euler over one substep with acceleration `qdd`, within the limits.
    fn integrate(&mut self, qdd: f64, lim: &Limits) {
        let qd = (self.qd + qdd * SUBSTEP_S).clamp(-lim.velocity, lim.velocity);
        self.qdd = (qd - self.qd) / SUBSTEP_S;
        self.qd = qd;
        self.q += self.qd * SUBSTEP_S;
        if self.q < lim.lower {
            self.q = lim.lower;
            self.qd = self.qd.max(0.0);
        } else if self.q > lim.upper {
            self.q = lim.upper;
            self.qd = self.qd.min(0.0);
        }
    }
}

impl JointState {
    /// Advances one substep following a reference trajectory (stream mode): the drive
    /// commands the reference acceleration plus PD feedback on the tracking error, and
    /// compensates its own friction (computed torque on a unit inertia). Limits hold.
    pub fn track(&mut self, g: &JointGains, q_ref: f64, qd_ref: f64, a_ref: f64, lim: &Limits) {
        let wn = g.natural_freq_rad_s;
        let (kp, kd) = (wn * wn, 2.0 * g.damping_ratio * wn);
        self.integral = 0.0;
        self.integrate(a_ref + kp * (q_ref - self.q) + kd * (qd_ref - self.qd), lim);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const FREE: Limits = Limits {
        lower: -10.0,
        upper: 10.0,
        velocity: 100.0,
    };

    #[test]
    fn pid_reaches_and_holds_the_setpoint() {
        let g = JointGains::default();
        let mut s = JointState::at(0.0);
        for _ in 0..3000 {
            s.step(&g, 0.3, &FREE);
        }
        assert!((s.q - 0.3).abs() < 1e-4, "{s:?}");
        assert!(s.qd.abs() < 1e-3, "{s:?}");
    }

    #[test]
    fn velocity_and_position_limits_hold() {
        let g = JointGains::default();
        let lim = Limits {
            lower: -0.1,
            upper: 0.2,
            velocity: 0.5,
        };
        let mut s = JointState::at(0.0);
        for _ in 0..2000 {
            s.step(&g, 1.0, &lim);
            assert!(s.qd.abs() <= 0.5 + 1e-12);
            assert!(s.q <= 0.2 + 1e-12);
        }
        assert!((s.q - 0.2).abs() < 1e-12);
    }
}
