//! PBILc (Sebag and Ducoulombier 1998), exactly as the paper's section V states it: a univariate
//! Gaussian per variable; each iteration samples `P` individuals, and with learning rate `alpha`
//! - eq. (13): `mu <- (1 - alpha) mu + alpha (x_best + x_2nd_best - x_worst)`,
//! - eq. (14): `sigma <- (1 - alpha) sigma + alpha std(Q best)` (population standard deviation).
//!
//! Samples are clamped into the variable bounds, and so is the mean (the update
//! `best + 2nd - worst` can leave them). "Worst" is the worst of the whole population. The
//! update learns from the scores as [`super::evaluate_selected`] leaves them: only the
//! population's best has its evaluation completed ([`Optimizer::selected`]).

use super::{Candidate, Optimizer};
use rand::RngExt;
use rand::rngs::StdRng;
use rand_distr::StandardNormal;

/// PBILc's parameters.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PbilcSettings {
    /// Population size P.
    pub population: usize,
    /// Selected Q (2 <= Q < P).
    pub selected: usize,
    /// Learning rate alpha in (0, 1].
    pub learning_rate: f64,
}

/// The PBILc state: the model and the bounds.
#[derive(Clone, Debug, PartialEq)]
pub struct Pbilc {
    settings: PbilcSettings,
    mean: Vec<f64>,
    sigma: Vec<f64>,
    lower: Vec<f64>,
    upper: Vec<f64>,
}

impl Pbilc {
    /// Start at `mean` with spread `sigma` inside `[lower, upper]`.
    pub fn new(
        settings: PbilcSettings,
        mean: &[f64],
        sigma: &[f64],
        lower: &[f64],
        upper: &[f64],
    ) -> Pbilc {
        Pbilc {
            settings,
            mean: mean.to_vec(),
            sigma: sigma.to_vec(),
            lower: lower.to_vec(),
            upper: upper.to_vec(),
        }
    }
}

impl Optimizer for Pbilc {
    fn name(&self) -> &'static str {
        "pbilc"
    }

    fn ask(&mut self, rng: &mut StdRng) -> Vec<Vec<f64>> {
        (0..self.settings.population)
            .map(|_| {
                (0..self.mean.len())
                    .map(|i| {
                        let z: f64 = rng.sample(StandardNormal);
                        (self.mean[i] + self.sigma[i] * z).clamp(self.lower[i], self.upper[i])
                    })
                    .collect()
            })
            .collect()
    }

    fn tell(&mut self, population: &[Candidate]) {
        if population.len() < 2 {
            return;
        }
        let mut order: Vec<&Candidate> = population.iter().collect();
        order.sort_by(|a, b| a.eval.cost.total_cmp(&b.eval.cost));
        let (best, second, worst) = (order[0], order[1], order[order.len() - 1]);
        let q = self.settings.selected.clamp(2, order.len());
        let a = self.settings.learning_rate;
        for i in 0..self.mean.len() {
            let target = best.x[i] + second.x[i] - worst.x[i];
            self.mean[i] =
                ((1.0 - a) * self.mean[i] + a * target).clamp(self.lower[i], self.upper[i]);
            let m = order[..q].iter().map(|c| c.x[i]).sum::<f64>() / q as f64;
            let var = order[..q]
                .iter()
                .map(|c| (c.x[i] - m) * (c.x[i] - m))
                .sum::<f64>()
                / q as f64;
            self.sigma[i] = (1.0 - a) * self.sigma[i] + a * var.sqrt();
        }
    }

    fn model(&self) -> (Vec<f64>, Vec<f64>) {
        (self.mean.clone(), self.sigma.clone())
    }

    /// None beyond the population's best, which [`super::evaluate_selected`] always completes:
    /// PBILc learns from the first part of the evaluation (for the gait, the cycle: the paper's
    /// problem has no walk's start and stop), and the costlier rest only guards the best so far,
    /// so that a candidate it refuses never becomes the result.
    fn selected(&self, population: &[Candidate]) -> Option<Vec<usize>> {
        let _ = population;
        Some(Vec::new())
    }
}
