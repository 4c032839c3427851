//! The default optimiser: a full-covariance Gaussian EDA whose estimation step is the one of
//! CMA-ES. Each iteration samples `P` candidates from `N(m, sigma^2 C)` and re-estimates the
//! model from them, as in Hansen's "The CMA Evolution Strategy: A Tutorial" (2016), with these
//! parts:
//!
//! - estimation: the mean is the weighted maximum-likelihood mean of the `mu` best (log-rank
//!   weights `ln(mu + 1/2) - ln i`); the covariance learns from the same weighted sample
//!   (rank-mu), from an evolution path of the mean's moves (rank-one), and, with negative
//!   weights, from the worst (the active update; tutorial eqs. 46-47 and 53);
//! - learning rates: the tutorial's, except `alpha_cov` (6 by default instead of 2), which makes
//!   the covariance learn about three times faster: our runs have a few hundred iterations;
//! - step size: cumulative step-size adaptation (the path-length rule, eqs. 43-44);
//! - mirrored sampling with pairwise selection (Auger, Brockhoff and Hansen, "Mirrored sampling
//!   in evolution strategies with weighted recombination", GECCO 2011): each draw `z` is used as
//!   `m + sigma y` and `m - sigma y`, and only the better of the two may be selected, which keeps
//!   the step-size rule unbiased; the model is then estimated from `P/2` directions;
//! - bounds without bias: a candidate is evaluated clamped into the box, but the model learns
//!   from the unclamped sample, ranked with a quadratic penalty on its distance outside the box
//!   (in units of the sampling spread, weighted by the population's interquartile cost range);
//! - restarts (optional): the model goes back to its initial spread around the initial mean
//!   when the spread has collapsed to `restart_spread` times the initial one.
//!
//! In other words it is active CMA-ES with mirrored sampling and pairwise selection, written as
//! an estimation of distribution algorithm. Everything random comes from the injected RNG in a
//! fixed order (`P/2` or `P` standard normal vectors per iteration), and the update uses only
//! the scored population in the order it was asked for, so a run is bit-for-bit reproducible
//! whatever the number of evaluation threads.

use super::{Candidate, Optimizer};
use nalgebra::{DMatrix, DVector, SymmetricEigen};
use rand::RngExt;
use rand::rngs::StdRng;
use rand_distr::StandardNormal;

/// The EDA's parameters; the learning rates follow from these and the dimension.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct GaussianEdaSettings {
    /// Population P, candidates sampled per iteration (>= 4; even when `mirrored`).
    pub population: usize,
    /// mu, the number of best directions with positive weights: 1 <= mu < P/2 when `mirrored`
    /// (there are P/2 directions), 1 <= mu < P otherwise.
    pub selected: usize,
    /// Mirrored sampling with pairwise selection.
    pub mirrored: bool,
    /// The active (negative-weight) covariance update from the worst directions.
    pub active: bool,
    /// Restart when the largest sampling standard deviation falls below this fraction of the
    /// initial one, in [0, 1) (0: never).
    pub restart_spread: f64,
    /// alpha_cov, the tutorial's covariance learning-rate factor in (0, 50] (the tutorial's
    /// value is 2): `c_1` and `c_mu` grow about in proportion. A larger value learns the
    /// variables' interactions in fewer iterations, which pays at our budgets of a few hundred
    /// iterations.
    pub alpha_cov: f64,
}

impl GaussianEdaSettings {
    /// Mirrored and active, `mu` = a quarter of the population (half the directions),
    /// `alpha_cov` = 6, no restarts.
    pub fn new(population: usize) -> GaussianEdaSettings {
        GaussianEdaSettings {
            population,
            selected: (population / 4).max(1),
            mirrored: true,
            active: true,
            restart_spread: 0.0,
            alpha_cov: 6.0,
        }
    }

    /// The number of directions ranked per iteration.
    pub fn directions(&self) -> usize {
        if self.mirrored {
            self.population / 2
        } else {
            self.population
        }
    }

    /// Check every field against its bound.
    pub fn validate(&self) -> Result<(), EdaError> {
        let bad = |field: &'static str, value: f64, bound: &'static str| {
            Err(EdaError::Setting {
                field,
                value,
                bound,
            })
        };
        if self.population < 4 {
            return bad("population", self.population as f64, "an integer >= 4");
        }
        if self.mirrored && !self.population.is_multiple_of(2) {
            return bad(
                "population",
                self.population as f64,
                "even (mirrored sampling draws pairs)",
            );
        }
        if self.selected < 1 || self.selected >= self.directions() {
            let bound = if self.mirrored {
                "1 <= mu < P/2 (P/2 mirrored directions)"
            } else {
                "1 <= mu < P"
            };
            return bad("selected", self.selected as f64, bound);
        }
        if !(0.0..1.0).contains(&self.restart_spread) {
            return bad("restart_spread", self.restart_spread, "in [0, 1)");
        }
        if !(self.alpha_cov > 0.0 && self.alpha_cov <= 50.0) {
            return bad("alpha_cov", self.alpha_cov, "in (0, 50]");
        }
        Ok(())
    }
}

/// Why an EDA cannot be built.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum EdaError {
    /// A setting out of its bounds.
    #[error("eda.{field} = {value} is out of bounds: must be {bound}")]
    Setting {
        /// The field.
        field: &'static str,
        /// Its value.
        value: f64,
        /// The bound it breaks.
        bound: &'static str,
    },
    /// The start, spread and bounds disagree.
    #[error("eda start: {0}")]
    Start(String),
}

/// The weights and learning rates of the tutorial's table 1, for `lambda` ranked directions.
#[derive(Clone, Debug, PartialEq)]
struct Rates {
    /// One weight per rank, best first: positive for the `mu` best (summing to 1), negative
    /// (active) or zero for the rest.
    weights: Vec<f64>,
    mu_eff: f64,
    c_sigma: f64,
    d_sigma: f64,
    c_c: f64,
    c_1: f64,
    c_mu: f64,
    /// E||N(0, I)||.
    chi_n: f64,
}

impl Rates {
    fn new(n: usize, s: &GaussianEdaSettings) -> Rates {
        let (lambda, mu, active, alpha) = (s.directions(), s.selected, s.active, s.alpha_cov);
        let nf = n as f64;
        let raw: Vec<f64> = (1..=lambda)
            .map(|i| (mu as f64 + 0.5).ln() - (i as f64).ln())
            .collect();
        let pos: f64 = raw[..mu].iter().sum();
        let pos_sq: f64 = raw[..mu].iter().map(|w| w * w).sum();
        let mu_eff = pos * pos / pos_sq;
        let neg: f64 = raw[mu..].iter().filter(|w| **w < 0.0).map(|w| -w).sum();
        let neg_sq: f64 = raw[mu..].iter().map(|w| w * w).sum();
        let mu_eff_neg = if neg_sq > 0.0 {
            neg * neg / neg_sq
        } else {
            0.0
        };
        let c_sigma = (mu_eff + 2.0) / (nf + mu_eff + 5.0);
        let d_sigma = 1.0 + 2.0 * (((mu_eff - 1.0) / (nf + 1.0)).sqrt() - 1.0).max(0.0) + c_sigma;
        let c_c = (4.0 + mu_eff / nf) / (nf + 4.0 + 2.0 * mu_eff / nf);
        // With a large alpha_cov on a small problem, c_1 + c_mu must stay below 1.
        let c_1 = (alpha / ((nf + 1.3).powi(2) + mu_eff)).min(0.5);
        let c_mu = (0.9 - c_1).min(
            alpha * (mu_eff - 2.0 + 1.0 / mu_eff) / ((nf + 2.0).powi(2) + alpha * mu_eff / 2.0),
        );
        // The negative weights' total (tutorial eq. 53): no more than the positive update can
        // balance, and small enough to keep C positive definite.
        let alpha_neg = (1.0 + c_1 / c_mu)
            .min(1.0 + 2.0 * mu_eff_neg / (mu_eff + 2.0))
            .min((1.0 - c_1 - c_mu) / (nf * c_mu));
        let weights = raw
            .iter()
            .enumerate()
            .map(|(i, &w)| match (i < mu, active && neg > 0.0) {
                (true, _) => w / pos,
                (false, true) => alpha_neg * w.min(0.0) / neg,
                (false, false) => 0.0,
            })
            .collect();
        Rates {
            weights,
            mu_eff,
            c_sigma,
            d_sigma,
            c_c,
            c_1,
            c_mu,
            chi_n: nf.sqrt() * (1.0 - 1.0 / (4.0 * nf) + 1.0 / (21.0 * nf * nf)),
        }
    }
}

/// The model `N(m, sigma^2 C)` with `C = B diag(d)^2 B^T`.
#[derive(Clone, Debug, PartialEq)]
struct Model {
    mean: DVector<f64>,
    sigma: f64,
    cov: DMatrix<f64>,
    /// Eigenvectors of `cov`, by column.
    basis: DMatrix<f64>,
    /// Square roots of the eigenvalues.
    scales: DVector<f64>,
    /// `C^(-1/2)`.
    inv_sqrt: DMatrix<f64>,
    /// The step-size path.
    p_sigma: DVector<f64>,
    /// The covariance (rank-one) path.
    p_c: DVector<f64>,
    /// Iterations since the model was (re)started.
    age: u32,
}

impl Model {
    /// Mean `mean`, independent spreads `spread`: `sigma` is the largest, `C` the ratios squared.
    fn new(mean: &[f64], spread: &[f64]) -> Model {
        let n = mean.len();
        let sigma = spread.iter().copied().fold(0.0, f64::max);
        let diag = DVector::from_iterator(n, spread.iter().map(|s| (s / sigma).powi(2)));
        let mut m = Model {
            mean: DVector::from_column_slice(mean),
            sigma,
            cov: DMatrix::from_diagonal(&diag),
            basis: DMatrix::identity(n, n),
            scales: DVector::from_element(n, 1.0),
            inv_sqrt: DMatrix::identity(n, n),
            p_sigma: DVector::zeros(n),
            p_c: DVector::zeros(n),
            age: 0,
        };
        m.decompose();
        m
    }

    /// Eigen-decomposition of the (symmetrised) covariance, eigenvalues floored at 1e-14 of the
    /// largest so that `C^(-1/2)` exists.
    fn decompose(&mut self) {
        self.cov = (&self.cov + self.cov.transpose()) * 0.5;
        let eig = SymmetricEigen::new(self.cov.clone());
        let top = eig.eigenvalues.max().max(f64::MIN_POSITIVE);
        self.scales = eig.eigenvalues.map(|v| v.max(top * 1e-14).sqrt());
        self.basis = eig.eigenvectors;
        let inv = DMatrix::from_diagonal(&self.scales.map(|d| 1.0 / d));
        self.inv_sqrt = &self.basis * inv * self.basis.transpose();
    }

    /// `B diag(d) z`, a sample of `N(0, C)`.
    fn shape(&self, z: &DVector<f64>) -> DVector<f64> {
        &self.basis * self.scales.component_mul(z)
    }

    /// The sampling standard deviation of each variable, `sigma sqrt(C_ii)`.
    fn spread(&self) -> DVector<f64> {
        self.cov.diagonal().map(|v| self.sigma * v.max(0.0).sqrt())
    }
}

/// The EDA's state: the model, the samples awaiting their scores, the bounds.
#[derive(Clone, Debug, PartialEq)]
pub struct GaussianEda {
    settings: GaussianEdaSettings,
    rates: Rates,
    model: Model,
    /// The unclamped steps `y` (candidate = clamp(m + sigma y)) of the population last asked.
    pending: Vec<DVector<f64>>,
    /// The mean the pending population was drawn around.
    drawn_from: DVector<f64>,
    initial_mean: Vec<f64>,
    initial_spread: Vec<f64>,
    lower: DVector<f64>,
    upper: DVector<f64>,
    restarts: u32,
}

impl GaussianEda {
    /// Start at `mean` with independent spreads `sigma` inside `[lower, upper]`.
    pub fn new(
        settings: GaussianEdaSettings,
        mean: &[f64],
        sigma: &[f64],
        lower: &[f64],
        upper: &[f64],
    ) -> Result<GaussianEda, EdaError> {
        settings.validate()?;
        let n = mean.len();
        if n == 0 || sigma.len() != n || lower.len() != n || upper.len() != n {
            return Err(EdaError::Start(format!(
                "mean, sigma, lower and upper need one equal, non-zero length (got {n}, {}, {}, {})",
                sigma.len(),
                lower.len(),
                upper.len()
            )));
        }
        if let Some(i) = (0..n).find(|&i| !(sigma[i] > 0.0 && sigma[i].is_finite())) {
            return Err(EdaError::Start(format!(
                "sigma[{i}] = {} must be > 0",
                sigma[i]
            )));
        }
        if let Some(i) = (0..n).find(|&i| !(lower[i] <= mean[i] && mean[i] <= upper[i])) {
            return Err(EdaError::Start(format!(
                "mean[{i}] = {} is outside [{}, {}]",
                mean[i], lower[i], upper[i]
            )));
        }
        let rates = Rates::new(n, &settings);
        let model = Model::new(mean, sigma);
        Ok(GaussianEda {
            settings,
            rates,
            drawn_from: model.mean.clone(),
            model,
            pending: Vec::new(),
            initial_mean: mean.to_vec(),
            initial_spread: sigma.to_vec(),
            lower: DVector::from_column_slice(lower),
            upper: DVector::from_column_slice(upper),
            restarts: 0,
        })
    }

    /// The settings.
    pub fn settings(&self) -> &GaussianEdaSettings {
        &self.settings
    }

    /// The global step size `sigma`.
    pub fn sigma(&self) -> f64 {
        self.model.sigma
    }

    /// The model covariance without the step size.
    pub fn covariance(&self) -> &DMatrix<f64> {
        &self.model.cov
    }

    /// Restarts so far.
    pub fn restarts(&self) -> u32 {
        self.restarts
    }

    /// The weight of each rank, best first (positive weights sum to 1).
    pub fn weights(&self) -> &[f64] {
        &self.rates.weights
    }

    fn dim(&self) -> usize {
        self.model.mean.len()
    }

    fn clamp(&self, x: &DVector<f64>) -> DVector<f64> {
        x.zip_zip_map(&self.lower, &self.upper, |v, l, u| v.clamp(l, u))
    }

    /// Ranking costs: the evaluated (clamped) cost plus `gamma` times the squared distance of
    /// the unclamped sample outside the box in units of the sampling spread, with `gamma` the
    /// interquartile range of the population's costs (so one spread outside costs about as
    /// much as the middle half of the population differs).
    fn ranking_costs(&self, population: &[Candidate]) -> Vec<f64> {
        let mut sorted: Vec<f64> = population.iter().map(|c| c.eval.cost).collect();
        sorted.sort_by(f64::total_cmp);
        let (q1, q3) = (sorted[sorted.len() / 4], sorted[3 * sorted.len() / 4]);
        let gamma = if (q3 - q1).is_finite() && q3 > q1 {
            q3 - q1
        } else {
            1e-12 * (1.0 + q1.abs().min(1e300))
        };
        let spread = self.model.spread();
        population
            .iter()
            .zip(&self.pending)
            .map(|(c, y)| {
                let x = &self.drawn_from + y * self.model.sigma;
                let outside = (&x - self.clamp(&x)).component_div(&spread);
                c.eval.cost + gamma * outside.norm_squared()
            })
            .collect()
    }

    /// The population indices of the directions, best first: with mirroring, the better of
    /// each pair.
    fn ranked_indices(&self, population: &[Candidate]) -> Vec<usize> {
        let f = self.ranking_costs(population);
        let mut entries: Vec<(f64, usize)> = if self.settings.mirrored {
            (0..self.pending.len() / 2)
                .map(|k| {
                    let (a, b) = (2 * k, 2 * k + 1);
                    let w = if f[b].total_cmp(&f[a]).is_lt() { b } else { a };
                    (f[w], w)
                })
                .collect()
        } else {
            f.iter().copied().zip(0..).collect()
        };
        entries.sort_by(|a, b| a.0.total_cmp(&b.0));
        entries.into_iter().map(|(_, i)| i).collect()
    }

    /// The directions, best first: with mirroring, the better of each pair (its signed step).
    fn ranked_steps(&self, population: &[Candidate]) -> Vec<&DVector<f64>> {
        self.ranked_indices(population)
            .into_iter()
            .map(|i| &self.pending[i])
            .collect()
    }

    /// One estimation step from the ranked steps (tutorial eqs. 41 to 47).
    fn update(&mut self, ranked: &[&DVector<f64>]) {
        let n = self.dim();
        let r = &self.rates;
        let m = &mut self.model;
        let mu = self.settings.selected;
        let mut y_w = DVector::zeros(n);
        for (w, y) in r.weights[..mu].iter().zip(ranked) {
            y_w.axpy(*w, y, 1.0);
        }
        m.mean = &self.drawn_from + &y_w * m.sigma;
        m.age += 1;
        let c_s = r.c_sigma;
        let white = &m.inv_sqrt * &y_w;
        m.p_sigma = &m.p_sigma * (1.0 - c_s) + white * (c_s * (2.0 - c_s) * r.mu_eff).sqrt();
        let decay = 1.0 - (1.0 - c_s).powi(2 * m.age as i32);
        let stalled = m.p_sigma.norm() / decay.sqrt() >= (1.4 + 2.0 / (n as f64 + 1.0)) * r.chi_n;
        let h_sigma = if stalled { 0.0 } else { 1.0 };
        let c_c = r.c_c;
        m.p_c = &m.p_c * (1.0 - c_c) + &y_w * (h_sigma * (c_c * (2.0 - c_c) * r.mu_eff).sqrt());
        let delta = (1.0 - h_sigma) * c_c * (2.0 - c_c);
        let sum_w: f64 = r.weights.iter().sum();
        let mut cov = &m.cov * (1.0 + r.c_1 * delta - r.c_1 - r.c_mu * sum_w);
        cov.ger(r.c_1, &m.p_c, &m.p_c, 1.0);
        for (w, y) in r.weights.iter().zip(ranked) {
            let w = if *w < 0.0 {
                // Negative weights scaled by n / ||C^(-1/2) y||^2 (eq. 46).
                w * n as f64 / (&m.inv_sqrt * *y).norm_squared().max(1e-300)
            } else {
                *w
            };
            if w != 0.0 {
                cov.ger(r.c_mu * w, y, y, 1.0);
            }
        }
        m.cov = cov;
        let log_step = (c_s / r.d_sigma) * (m.p_sigma.norm() / r.chi_n - 1.0);
        m.sigma *= log_step.min(1.0).exp();
        m.decompose();
    }

    /// Cap the spread at the box's widest side, restart when it has collapsed or broken.
    fn keep_in_range(&mut self) {
        let widest = (&self.upper - &self.lower).max();
        let largest = self.model.spread().max();
        if largest > widest && widest > 0.0 {
            self.model.sigma *= widest / largest;
        }
        let first = self.initial_spread.iter().copied().fold(0.0, f64::max);
        let broken = !(self.model.sigma.is_finite() && self.model.sigma > 0.0)
            || self.model.mean.iter().any(|v| !v.is_finite());
        let collapsed = self.model.spread().max() < self.settings.restart_spread * first;
        if broken || collapsed {
            self.restarts += 1;
            self.model = Model::new(&self.initial_mean, &self.initial_spread);
        }
    }
}

impl Optimizer for GaussianEda {
    fn name(&self) -> &'static str {
        "eda"
    }

    fn ask(&mut self, rng: &mut StdRng) -> Vec<Vec<f64>> {
        let n = self.dim();
        let draws = self.settings.directions();
        self.pending.clear();
        for _ in 0..draws {
            let z = DVector::from_iterator(n, (0..n).map(|_| rng.sample::<f64, _>(StandardNormal)));
            let y = self.model.shape(&z);
            if self.settings.mirrored {
                self.pending.push(y.clone());
                self.pending.push(-y);
            } else {
                self.pending.push(y);
            }
        }
        self.drawn_from = self.model.mean.clone();
        self.pending
            .iter()
            .map(|y| {
                let x = &self.drawn_from + y * self.model.sigma;
                self.clamp(&x).iter().copied().collect()
            })
            .collect()
    }

    fn tell(&mut self, population: &[Candidate]) {
        if population.len() != self.pending.len() || population.is_empty() {
            return;
        }
        let ranked: Vec<DVector<f64>> =
            self.ranked_steps(population).into_iter().cloned().collect();
        let refs: Vec<&DVector<f64>> = ranked.iter().collect();
        self.update(&refs);
        self.pending.clear();
        self.keep_in_range();
    }

    /// The `mu` best directions (with mirroring: the better of each pair), ranked as
    /// [`Optimizer::tell`] ranks them: the candidates the mean and the positive covariance update
    /// learn from.
    fn selected(&self, population: &[Candidate]) -> Option<Vec<usize>> {
        if population.len() != self.pending.len() || population.is_empty() {
            return None;
        }
        let mut ranked = self.ranked_indices(population);
        ranked.truncate(self.settings.selected);
        Some(ranked)
    }

    fn model(&self) -> (Vec<f64>, Vec<f64>) {
        (
            self.model.mean.iter().copied().collect(),
            self.model.spread().iter().copied().collect(),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn eda(settings: GaussianEdaSettings) -> GaussianEda {
        GaussianEda::new(settings, &[0.0; 5], &[0.5; 5], &[-1.0; 5], &[1.0; 5]).expect("valid")
    }

    #[test]
    fn weights_follow_the_tutorial() {
        let e = eda(GaussianEdaSettings::new(16));
        let w = e.weights();
        assert_eq!(w.len(), 8, "P/2 mirrored directions");
        let pos: f64 = w.iter().filter(|v| **v > 0.0).sum();
        assert!((pos - 1.0).abs() < 1e-12, "positive weights sum to {pos}");
        assert_eq!(w.iter().filter(|v| **v > 0.0).count(), 4);
        assert!(w.windows(2).all(|p| p[0] > p[1]), "decreasing: {w:?}");
        assert!(w[7] < 0.0, "active: the worst gets a negative weight");
        let passive = eda(GaussianEdaSettings {
            active: false,
            ..GaussianEdaSettings::new(16)
        });
        assert!(passive.weights()[4..].iter().all(|v| *v == 0.0));
    }

    #[test]
    fn mirrored_pairs_are_symmetric_and_clamped() {
        let mut e = eda(GaussianEdaSettings::new(8));
        let mut rng = StdRng::seed_from_u64(3);
        let xs = e.ask(&mut rng);
        assert_eq!(xs.len(), 8);
        for pair in e.pending.chunks(2) {
            assert_eq!(pair[0], -&pair[1]);
        }
        assert!(xs.iter().flatten().all(|v| (-1.0..=1.0).contains(v)));
    }

    #[test]
    fn settings_name_the_field_and_bound() {
        let odd = GaussianEdaSettings::new(9).validate().unwrap_err();
        assert!(odd.to_string().contains("eda.population = 9"), "{odd}");
        let mut s = GaussianEdaSettings::new(16);
        s.selected = 8;
        let e = s.validate().unwrap_err().to_string();
        assert!(
            e.contains("eda.selected = 8") && e.contains("mu < P/2"),
            "{e}"
        );
        s.selected = 4;
        s.restart_spread = 1.0;
        let e = s.validate().unwrap_err().to_string();
        assert!(e.contains("restart_spread") && e.contains("[0, 1)"), "{e}");
    }
}
