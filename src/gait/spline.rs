//! Periodic C2 cubic splines through knots, for many channels (joints) at once.
//!
//! With knots `t_0 < ... < t_{n-1}` in one period `P` and values `y_i`, the second derivatives
//! `M_i` solve the cyclic tridiagonal system
//! `h_{i-1} M_{i-1} + 2 (h_{i-1} + h_i) M_i + h_i M_{i+1} = 6 ((y_{i+1} - y_i)/h_i - (y_i - y_{i-1})/h_{i-1})`
//! (indices modulo n, `h_i = t_{i+1} - t_i`, `t_n = t_0 + P`), so position, velocity and
//! acceleration are continuous at every knot and across periods. The system depends only on the
//! knot times: it is inverted once and applied to every channel.

use nalgebra::DMatrix;

/// Why a spline could not be built.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum SplineError {
    /// Knot times must increase strictly and fit inside one period.
    #[error("spline knots must increase strictly within one period of {period} s")]
    Knots {
        /// The period.
        period: f64,
    },
    /// Every knot needs one value per channel.
    #[error("spline knot {knot} has {got} values, expected {expected}")]
    Channels {
        /// The knot.
        knot: usize,
        /// Its value count.
        got: usize,
        /// The channel count.
        expected: usize,
    },
}

/// A periodic cubic spline with several channels.
#[derive(Clone, Debug, PartialEq)]
pub struct PeriodicSpline {
    period: f64,
    knots: Vec<f64>,
    /// `values[k][c]`: channel `c` at knot `k`.
    values: Vec<Vec<f64>>,
    /// Second derivatives, same layout.
    second: Vec<Vec<f64>>,
}

/// Value, first and second derivative of one channel.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SplinePoint {
    /// Value.
    pub y: f64,
    /// First derivative.
    pub dy: f64,
    /// Second derivative.
    pub ddy: f64,
}

impl PeriodicSpline {
    /// Build through `values[k]` at `knots[k]` (at least 3 knots), period `period`.
    pub fn new(knots: &[f64], values: &[Vec<f64>], period: f64) -> Result<Self, SplineError> {
        let n = knots.len();
        let ok = n >= 3
            && period.is_finite()
            && period > 0.0
            && knots.windows(2).all(|w| w[1] > w[0])
            && knots[n - 1] - knots[0] < period;
        if !ok || values.len() != n {
            return Err(SplineError::Knots { period });
        }
        let channels = values[0].len();
        if let Some((k, v)) = values.iter().enumerate().find(|(_, v)| v.len() != channels) {
            return Err(SplineError::Channels {
                knot: k,
                got: v.len(),
                expected: channels,
            });
        }
        let h: Vec<f64> = (0..n)
            .map(|i| {
                if i + 1 < n {
                    knots[i + 1] - knots[i]
                } else {
                    knots[0] + period - knots[n - 1]
                }
            })
            .collect();
        let mut a = DMatrix::<f64>::zeros(n, n);
        for i in 0..n {
            let prev = (i + n - 1) % n;
            a[(i, prev)] += h[prev];
            a[(i, i)] += 2.0 * (h[prev] + h[i]);
            a[(i, (i + 1) % n)] += h[i];
        }
        // Diagonally dominant, hence invertible.
        let inv = a.try_inverse().ok_or(SplineError::Knots { period })?;
        let mut second = vec![vec![0.0; channels]; n];
        for c in 0..channels {
            let rhs: Vec<f64> = (0..n)
                .map(|i| {
                    let prev = (i + n - 1) % n;
                    let next = (i + 1) % n;
                    6.0 * ((values[next][c] - values[i][c]) / h[i]
                        - (values[i][c] - values[prev][c]) / h[prev])
                })
                .collect();
            for (i, row) in second.iter_mut().enumerate() {
                row[c] = (0..n).map(|k| inv[(i, k)] * rhs[k]).sum();
            }
        }
        Ok(Self {
            period,
            knots: knots.to_vec(),
            values: values.to_vec(),
            second,
        })
    }

    /// The period.
    pub fn period(&self) -> f64 {
        self.period
    }

    /// Number of channels.
    pub fn channels(&self) -> usize {
        self.values[0].len()
    }

    /// The knot times.
    pub fn knots(&self) -> &[f64] {
        &self.knots
    }

    /// Locate `t` (any real) in its segment: (segment index, time from the segment's start,
    /// segment length).
    fn locate(&self, t: f64) -> (usize, f64, f64) {
        let n = self.knots.len();
        let mut u = (t - self.knots[0]).rem_euclid(self.period) + self.knots[0];
        if u >= self.knots[0] + self.period {
            u = self.knots[0];
        }
        let i = match self.knots.iter().rposition(|k| *k <= u) {
            Some(i) => i,
            None => n - 1,
        };
        let h = if i + 1 < n {
            self.knots[i + 1] - self.knots[i]
        } else {
            self.knots[0] + self.period - self.knots[i]
        };
        (i, u - self.knots[i], h)
    }

    /// Channel `c` at time `t`.
    pub fn eval(&self, t: f64, c: usize) -> SplinePoint {
        let (i, s, h) = self.locate(t);
        let j = (i + 1) % self.knots.len();
        eval_segment(
            self.values[i][c],
            self.values[j][c],
            self.second[i][c],
            self.second[j][c],
            s,
            h,
        )
    }

    /// Every channel's value at `t` into `y` (and derivatives into `dy`, `ddy` when given).
    pub fn eval_all(
        &self,
        t: f64,
        y: &mut [f64],
        mut dy: Option<&mut [f64]>,
        mut ddy: Option<&mut [f64]>,
    ) {
        let (i, s, h) = self.locate(t);
        let j = (i + 1) % self.knots.len();
        for c in 0..y.len().min(self.channels()) {
            let p = eval_segment(
                self.values[i][c],
                self.values[j][c],
                self.second[i][c],
                self.second[j][c],
                s,
                h,
            );
            y[c] = p.y;
            if let Some(d) = dy.as_deref_mut() {
                d[c] = p.dy;
            }
            if let Some(d) = ddy.as_deref_mut() {
                d[c] = p.ddy;
            }
        }
    }
}

fn eval_segment(y0: f64, y1: f64, m0: f64, m1: f64, s: f64, h: f64) -> SplinePoint {
    let r = h - s;
    let c0 = y0 / h - m0 * h / 6.0;
    let c1 = y1 / h - m1 * h / 6.0;
    SplinePoint {
        y: m0 * r * r * r / (6.0 * h) + m1 * s * s * s / (6.0 * h) + c0 * r + c1 * s,
        dy: -m0 * r * r / (2.0 * h) + m1 * s * s / (2.0 * h) - c0 + c1,
        ddy: m0 * r / h + m1 * s / h,
    }
}

/// The quintic smoothstep `6x^5 - 15x^4 + 10x^3` on [0, 1]: 0 to 1 with zero first and second
/// derivatives at both ends, so blends made with it keep a trajectory C2.
pub fn smoother_step(x: f64) -> f64 {
    let x = x.clamp(0.0, 1.0);
    x * x * x * (x * (x * 6.0 - 15.0) + 10.0)
}
