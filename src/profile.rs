//! Time profiles of loads and prescribed motions.

use crate::scene::Profile;

impl Profile {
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
