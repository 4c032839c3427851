//! A full-covariance Gaussian EDA with adaptive variance scaling, meant as the default optimiser
//! (not yet selectable in the params: issue 5), stronger than the paper's univariate PBILc where
//! the variables interact (they do: the three key poses of one leg).
//!
//! The model is `N(mu, c C)`: a mean, a full covariance `C` and a scalar multiplier `c`. Each
//! iteration samples `P` candidates (clamped into the bounds), ranks them together with the best
//! candidate so far (elitism costs no evaluation), and truncates to the `Q` best. Then, in the
//! manner of AMaLGaM (Bosman, Grahl and Thierens 2008; Grahl et al.'s adaptive variance scaling):
//!
//! - the mean becomes the selected mean; a smoothed mean shift is kept, and a fraction of the next
//!   samples is moved along it (anticipated mean shift), which speeds up travel down a slope;
//! - `C <- (1 - eta_c) C + eta_c S`, with `S` the maximum-likelihood covariance of the selected
//!   around the new mean: the memory keeps `C` full rank even when `Q` is below the dimension;
//! - the multiplier `c` grows when an iteration improves on the best far from the mean (the
//!   improvements' mean lies more than `scale_threshold` standard deviations out along some
//!   axis: the model is too narrow), resets to 1 after a plain improvement, and shrinks once
//!   `patience` iterations have passed without one. It stays within `[min_scale, max_scale]`.
//! - a restart (optional) puts the model back to the initial spread around the best candidate
//!   when the largest sampling standard deviation falls below `restart_sigma`.
//!
//! Everything random comes from the injected RNG, in a fixed order, so a run is reproducible.

use super::{Candidate, Optimizer};
use nalgebra::{DMatrix, DVector};
use rand::RngExt;
use rand::rngs::StdRng;
use rand_distr::StandardNormal;

/// The EDA's parameters. [`GaussianEdaSettings::new`] derives the rates from the dimension.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct GaussianEdaSettings {
    /// Population P, candidates sampled per iteration (at least 3).
    pub population: usize,
    /// Selected Q, the truncation (2 <= Q <= P).
    pub selected: usize,
    /// eta_c in (0, 1]: how much of the selected covariance enters `C` per iteration.
    pub covariance_rate: f64,
    /// eta_shift in (0, 1]: how much of the latest mean move enters the smoothed shift.
    pub shift_rate: f64,
    /// Fraction of each population moved along the shift, in [0, 1).
    pub shifted_fraction: f64,
    /// How far those move, in multiples of `c` times the shift (>= 0).
    pub shift_distance: f64,
    /// The multiplier's decrease factor in (0, 1); its increase factor is the inverse.
    pub scale_factor: f64,
    /// Standard deviations beyond which an improvement enlarges the model (> 0).
    pub scale_threshold: f64,
    /// Iterations without improvement before the multiplier shrinks below 1 (>= 1).
    pub patience: usize,
    /// Bounds of the multiplier `c` (0 < min <= 1 <= max).
    pub min_scale: f64,
    /// See `min_scale`.
    pub max_scale: f64,
    /// Restart when the largest sampling standard deviation falls below this (0: never).
    pub restart_sigma: f64,
    /// How the multiplier adapts.
    pub step: StepControl,
    /// Estimate the covariance around the previous mean (true) or the selected mean (false).
    pub about_old_mean: bool,
    /// Cumulation rate of the mean path in (0, 1].
    pub path_rate: f64,
    /// Damping of the path rule (> 0).
    pub path_damping: f64,
}

/// How the variance multiplier adapts.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StepControl {
    /// The standard-deviation-ratio rule.
    Sdr,
    /// Cumulative path length.
    Path,
}

impl GaussianEdaSettings {
    /// Settings for `dim` variables with population `population` and `selected` of them kept:
    /// the learning rates grow with the selection and fall with the dimension (AMaLGaM's
    /// guidelines), the shifted fraction is half the selected share, patience `25 + dim`.
    pub fn new(dim: usize, population: usize, selected: usize) -> GaussianEdaSettings {
        let (n, q) = (dim.max(1) as f64, selected.max(1) as f64);
        GaussianEdaSettings {
            population,
            selected,
            covariance_rate: 1.0 - (-1.1 * q.powf(1.2) / n.powf(1.6)).exp(),
            shift_rate: 1.0 - (-1.2 * q.powf(0.31) / n.sqrt()).exp(),
            shifted_fraction: 0.5 * q / population.max(1) as f64,
            shift_distance: 2.0,
            scale_factor: 0.9,
            scale_threshold: 1.0,
            patience: 25 + dim,
            min_scale: 1e-10,
            max_scale: 1e4,
            restart_sigma: 0.0,
            step: StepControl::Sdr,
            about_old_mean: false,
            path_rate: (q + 2.0) / (n + q + 5.0),
            path_damping: 1.0
                + 2.0 * (((q - 1.0) / (n + 1.0)).sqrt() - 1.0).max(0.0)
                + (q + 2.0) / (n + q + 5.0),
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
        let unit = |v: f64| v > 0.0 && v <= 1.0;
        if self.population < 3 {
            return bad("population", self.population as f64, ">= 3");
        }
        if self.selected < 2 || self.selected > self.population {
            return bad("selected", self.selected as f64, "2 <= Q <= population");
        }
        if !unit(self.covariance_rate) {
            return bad("covariance_rate", self.covariance_rate, "in (0, 1]");
        }
        if !unit(self.shift_rate) {
            return bad("shift_rate", self.shift_rate, "in (0, 1]");
        }
        if !(0.0..1.0).contains(&self.shifted_fraction) {
            return bad("shifted_fraction", self.shifted_fraction, "in [0, 1)");
        }
        if !(self.shift_distance >= 0.0 && self.shift_distance.is_finite()) {
            return bad("shift_distance", self.shift_distance, ">= 0");
        }
        if !(self.scale_factor > 0.0 && self.scale_factor < 1.0) {
            return bad("scale_factor", self.scale_factor, "in (0, 1)");
        }
        if !(self.scale_threshold > 0.0 && self.scale_threshold.is_finite()) {
            return bad("scale_threshold", self.scale_threshold, "> 0");
        }
        if self.patience < 1 {
            return bad("patience", 0.0, ">= 1");
        }
        if !(self.min_scale > 0.0 && self.min_scale <= 1.0) {
            return bad("min_scale", self.min_scale, "in (0, 1]");
        }
        if !(self.max_scale >= 1.0 && self.max_scale.is_finite()) {
            return bad("max_scale", self.max_scale, ">= 1");
        }
        if !(self.restart_sigma >= 0.0 && self.restart_sigma.is_finite()) {
            return bad("restart_sigma", self.restart_sigma, ">= 0");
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

/// The EDA's state: the model, the search memory and the bounds.
#[derive(Clone, Debug, PartialEq)]
pub struct GaussianEda {
    settings: GaussianEdaSettings,
    mean: DVector<f64>,
    cov: DMatrix<f64>,
    /// Lower Cholesky factor of `cov`.
    chol: DMatrix<f64>,
    scale: f64,
    shift: DVector<f64>,
    stall: usize,
    elite: Option<Candidate>,
    initial_sigma: Vec<f64>,
    lower: Vec<f64>,
    upper: Vec<f64>,
    restarts: u32,
    path: DVector<f64>,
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
        let cov = DMatrix::from_diagonal(&DVector::from_iterator(n, sigma.iter().map(|s| s * s)));
        let chol = DMatrix::from_diagonal(&DVector::from_column_slice(sigma));
        Ok(GaussianEda {
            settings,
            mean: DVector::from_column_slice(mean),
            cov,
            chol,
            scale: 1.0,
            shift: DVector::zeros(n),
            stall: 0,
            elite: None,
            initial_sigma: sigma.to_vec(),
            lower: lower.to_vec(),
            upper: upper.to_vec(),
            restarts: 0,
            path: DVector::zeros(n),
        })
    }

    /// The settings.
    pub fn settings(&self) -> &GaussianEdaSettings {
        &self.settings
    }

    /// The variance multiplier `c`.
    pub fn scale(&self) -> f64 {
        self.scale
    }

    /// Restarts so far.
    pub fn restarts(&self) -> u32 {
        self.restarts
    }

    /// The model covariance without the multiplier.
    pub fn covariance(&self) -> &DMatrix<f64> {
        &self.cov
    }

    fn clamp(&self, x: &mut DVector<f64>) {
        for (i, v) in x.iter_mut().enumerate() {
            *v = v.clamp(self.lower[i], self.upper[i]);
        }
    }

    fn dim(&self) -> usize {
        self.mean.len()
    }

    /// The candidates ranked best first, the elite among them.
    fn ranked<'a>(&'a self, population: &'a [Candidate]) -> Vec<&'a Candidate> {
        let elite = if std::env::var("EDA_NOELITE").is_ok() {
            None
        } else {
            self.elite.as_ref()
        };
        let mut order: Vec<&Candidate> = population.iter().chain(elite).collect();
        order.sort_by(|a, b| a.eval.cost.total_cmp(&b.eval.cost));
        order
    }

    /// Adapt the multiplier from the population's improvements on the elite.
    fn adapt_scale(&mut self, population: &[Candidate]) {
        let best = self.elite.as_ref().map_or(f64::INFINITY, |e| e.eval.cost);
        let better: Vec<&Candidate> = population.iter().filter(|c| c.eval.cost < best).collect();
        let s = &self.settings;
        if better.is_empty() {
            if self.scale <= 1.0 {
                self.stall += 1;
            }
            if self.scale > 1.0 || self.stall >= s.patience {
                self.scale *= s.scale_factor;
            }
            if self.scale < 1.0 && self.stall < s.patience {
                self.scale = 1.0;
            }
        } else {
            self.stall = 0;
            self.scale = self.scale.max(1.0);
            if self.improvement_ratio(&better) > s.scale_threshold {
                self.scale /= s.scale_factor;
            }
        }
        self.scale = self.scale.clamp(s.min_scale, s.max_scale);
    }

    /// How far the improvements' mean lies from the model mean, in standard deviations of `C`
    /// along the whitened axes (the largest of them).
    fn improvement_ratio(&self, better: &[&Candidate]) -> f64 {
        let n = self.dim();
        let mut d = DVector::zeros(n);
        for c in better {
            d += DVector::from_column_slice(&c.x);
        }
        d /= better.len() as f64;
        d -= &self.mean;
        self.chol
            .solve_lower_triangular(&d)
            .map_or(0.0, |w| w.amax())
    }

    /// Mean, shift and covariance from the selected candidates.
    fn estimate(&mut self, selected: &[&Candidate]) {
        let n = self.dim();
        let q = selected.len() as f64;
        let mut mean = DVector::zeros(n);
        for c in selected {
            mean += DVector::from_column_slice(&c.x);
        }
        mean /= q;
        let s = self.settings;
        self.shift = &self.shift * (1.0 - s.shift_rate) + (&mean - &self.mean) * s.shift_rate;
        let mut ml = DMatrix::zeros(n, n);
        let centre = if s.about_old_mean {
            self.mean.clone()
        } else {
            mean.clone()
        };
        let norm = match s.step {
            StepControl::Sdr => 1.0,
            StepControl::Path => self.scale,
        };
        for c in selected {
            let d = DVector::from_column_slice(&c.x) - &centre;
            ml.ger(1.0 / (q * norm), &d, &d, 1.0);
        }
        self.cov = &self.cov * (1.0 - s.covariance_rate) + ml * s.covariance_rate;
        self.mean = mean;
        self.factor();
    }

    /// Cholesky factor of the covariance, with a growing ridge if rounding made it indefinite.
    fn factor(&mut self) {
        let n = self.dim();
        self.cov = (&self.cov + self.cov.transpose()) * 0.5;
        let tiny = self.cov.trace() / n as f64 * 1e-14;
        let mut ridge = 0.0;
        for _ in 0..20 {
            let m = &self.cov + DMatrix::identity(n, n) * ridge;
            if let Some(c) = m.clone().cholesky() {
                self.cov = m;
                self.chol = c.unpack();
                return;
            }
            ridge = if ridge == 0.0 {
                tiny.max(1e-300)
            } else {
                ridge * 10.0
            };
        }
        self.reset_model();
    }

    /// The initial spread around the best candidate so far.
    fn reset_model(&mut self) {
        let sigma = DVector::from_column_slice(&self.initial_sigma);
        self.cov = DMatrix::from_diagonal(&sigma.map(|s| s * s));
        self.chol = DMatrix::from_diagonal(&sigma);
        if let Some(e) = &self.elite {
            self.mean = DVector::from_column_slice(&e.x);
        }
        self.scale = 1.0;
        self.shift.fill(0.0);
        self.path.fill(0.0);
        self.stall = 0;
    }

    /// The path rule: lengthen the multiplier when successive mean moves line up.
    fn follow_path(&mut self, step: &DVector<f64>, chol: &DMatrix<f64>, scale: f64) {
        let s = self.settings;
        let n = self.dim() as f64;
        let Some(w) = chol.solve_lower_triangular(step) else {
            return;
        };
        let w = w / scale.sqrt();
        let q = s.selected as f64;
        self.path =
            &self.path * (1.0 - s.path_rate) + w * ((s.path_rate * (2.0 - s.path_rate) * q).sqrt());
        let chi = n.sqrt() * (1.0 - 1.0 / (4.0 * n) + 1.0 / (21.0 * n * n));
        let log = 2.0 * s.path_rate / s.path_damping * (self.path.norm() / chi - 1.0);
        self.scale = (self.scale * log.min(1.0).exp()).clamp(s.min_scale, s.max_scale);
    }

    /// Largest sampling standard deviation, `sqrt(c C_ii)`.
    fn largest_sigma(&self) -> f64 {
        (self.scale * self.cov.diagonal().max()).sqrt()
    }
}

impl Optimizer for GaussianEda {
    fn name(&self) -> &'static str {
        "eda"
    }

    fn ask(&mut self, rng: &mut StdRng) -> Vec<Vec<f64>> {
        let n = self.dim();
        let s = self.settings;
        let shifted = (s.shifted_fraction * s.population as f64).floor() as usize;
        let root = self.scale.sqrt();
        let jump = &self.shift * (s.shift_distance * self.scale);
        (0..s.population)
            .map(|k| {
                let z =
                    DVector::from_iterator(n, (0..n).map(|_| rng.sample::<f64, _>(StandardNormal)));
                let mut x = &self.mean + &self.chol * z * root;
                if k < shifted {
                    x += &jump;
                }
                self.clamp(&mut x);
                x.iter().copied().collect()
            })
            .collect()
    }

    fn tell(&mut self, population: &[Candidate]) {
        if population.is_empty() {
            return;
        }
        if self.settings.step == StepControl::Sdr {
            self.adapt_scale(population);
        }
        let q = self.settings.selected;
        let ranked = self.ranked(population);
        let selected: Vec<Candidate> = ranked.iter().take(q).map(|c| (*c).clone()).collect();
        let best = selected[0].clone();
        let refs: Vec<&Candidate> = selected.iter().collect();
        let (old_mean, old_chol, old_scale) = (self.mean.clone(), self.chol.clone(), self.scale);
        self.estimate(&refs);
        if self.settings.step == StepControl::Path {
            let step = &self.mean - old_mean;
            self.follow_path(&step, &old_chol, old_scale);
        }
        if self
            .elite
            .as_ref()
            .is_none_or(|e| best.eval.cost < e.eval.cost)
        {
            self.elite = Some(best);
        }
        if self.settings.restart_sigma > 0.0 && self.largest_sigma() < self.settings.restart_sigma {
            self.restarts += 1;
            self.reset_model();
        }
    }

    fn model(&self) -> (Vec<f64>, Vec<f64>) {
        let sigma = self.cov.diagonal().map(|v| (self.scale * v).sqrt());
        (
            self.mean.iter().copied().collect(),
            sigma.iter().copied().collect(),
        )
    }
}
