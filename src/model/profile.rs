//! Time profiles of loads and prescribed motions, as the solver evaluates them (the scene's
//! `Profile` is mapped onto this type when the model is built).

use crate::scene;

/// A scalar function of time (s).
#[derive(Clone, Debug, PartialEq)]
pub enum Profile {
    Constant(f64),
    /// 0 before `t0`, `value` from `t0` on.
    Step {
        t0: f64,
        value: f64,
    },
    /// 0 before `t0`, linear to `value` at `t1`, held after.
    Ramp {
        t0: f64,
        t1: f64,
        value: f64,
    },
    /// Piecewise linear in `[t, v]` rows (times increasing), held constant outside.
    Table(Vec<[f64; 2]>),
    /// `amplitude sin(2 pi frequency t + phase)`.
    Sine {
        amplitude: f64,
        frequency: f64,
        phase: f64,
    },
}

impl Profile {
    /// The zero profile.
    pub const ZERO: Profile = Profile::Constant(0.0);

    /// The profile's value at time `t` (s).
    pub fn value(&self, t: f64) -> f64 {
        match self {
            Profile::Constant(v) => *v,
            Profile::Step { t0, value } => {
                if t >= *t0 {
                    *value
                } else {
                    0.0
                }
            }
            Profile::Ramp { t0, t1, value } => {
                if t <= *t0 {
                    0.0
                } else if t >= *t1 {
                    *value
                } else {
                    value * (t - t0) / (t1 - t0)
                }
            }
            Profile::Table(rows) => {
                if t <= rows[0][0] {
                    return rows[0][1];
                }
                for w in rows.windows(2) {
                    if t <= w[1][0] {
                        let f = (t - w[0][0]) / (w[1][0] - w[0][0]);
                        return w[0][1] + f * (w[1][1] - w[0][1]);
                    }
                }
                rows[rows.len() - 1][1]
            }
            Profile::Sine { amplitude, frequency, phase } => {
                amplitude * (2.0 * std::f64::consts::PI * frequency * t + phase).sin()
            }
        }
    }
}

impl From<&scene::Profile> for Profile {
    fn from(p: &scene::Profile) -> Self {
        match p {
            scene::Profile::Constant(v) => Profile::Constant(*v),
            scene::Profile::Step { t0, value } => Profile::Step { t0: *t0, value: *value },
            scene::Profile::Ramp { t0, t1, value } => Profile::Ramp { t0: *t0, t1: *t1, value: *value },
            scene::Profile::Table(rows) => Profile::Table(rows.clone()),
            scene::Profile::Sine { amplitude, frequency, phase } => {
                Profile::Sine { amplitude: *amplitude, frequency: *frequency, phase: *phase }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn profiles() {
        assert_eq!(Profile::Step { t0: 1.0, value: 2.0 }.value(0.5), 0.0);
        assert_eq!(Profile::Step { t0: 1.0, value: 2.0 }.value(1.0), 2.0);
        assert_eq!(Profile::Ramp { t0: 0.0, t1: 2.0, value: 4.0 }.value(0.5), 1.0);
        let t = Profile::Table(vec![[0.0, 0.0], [1.0, 10.0], [2.0, 0.0]]);
        assert_eq!(t.value(0.5), 5.0);
        assert_eq!(t.value(1.5), 5.0);
        assert_eq!(t.value(3.0), 0.0);
        assert_eq!(t.value(-1.0), 0.0);
    }
}
