//! Maximum-likelihood weights for the conditional logit over receptacles.
//!
//! Each case is one table object: its feature vector against every receptacle and
//! which receptacles are right (Housekeep accepts several). The objective is the mean,
//! over groups (one per development file, so that 400 Housekeep episodes do not drown
//! 64 household scenes; each with its share), of the mean log-probability of a right
//! receptacle, minus a small ridge. Damped Newton steps with backtracking: with ten weights the Hessian
//! is tiny. Written here because no crate fits a conditional logit whose answer may be
//! a set of alternatives.

use crate::memory::{MemoryFeatures, N_MEMORY};
use crate::{Feature, FeatureMask, Features, N_FEATURES};
use consor_knowledge::softmax;
use nalgebra::{DMatrix, DVector, SMatrix, SVector};

type Vector = SVector<f64, N_FEATURES>;
type Matrix = SMatrix<f64, N_FEATURES, N_FEATURES>;

/// One table object to learn from.
#[derive(Debug, Clone)]
pub struct Case {
    /// Features against each receptacle.
    pub features: Vec<Features>,
    /// Whether each receptacle is right.
    pub right: Vec<bool>,
}

/// Cases that weigh together: a development file, or copies made from one.
#[derive(Debug, Clone)]
pub struct Group<T> {
    /// Its share of the objective (shares are normalised over the non-empty groups).
    pub share: f64,
    /// Its cases.
    pub items: Vec<T>,
}

/// The non-empty groups, each with the weight of one of its items.
fn used<T>(groups: &[Group<T>]) -> Vec<(f64, &Vec<T>)> {
    let total: f64 = groups
        .iter()
        .filter(|g| !g.items.is_empty())
        .map(|g| g.share)
        .sum();
    groups
        .iter()
        .filter(|g| !g.items.is_empty() && g.share > 0.0)
        .map(|g| (g.share / total / g.items.len() as f64, &g.items))
        .collect()
}

/// Ridge on the weights' distance from their prior weights ([`Feature::prior_weight`];
/// per unit of mean log-likelihood).
pub const RIDGE: f64 = 1e-4;

/// The objective, its gradient and Hessian at `w`.
fn evaluate(groups: &[Group<Case>], w: &[f64], ridge: f64) -> (f64, Vector, Matrix) {
    let mut value = 0.0;
    let mut grad = Vector::zeros();
    let mut hess = Matrix::zeros();
    for (scale, group) in used(groups) {
        for case in group.iter() {
            let scores: Vec<f64> = case
                .features
                .iter()
                .map(|f| f.iter().zip(w).map(|(x, w)| x * w).sum())
                .collect();
            let p = softmax(&scores);
            let mass: f64 = p
                .iter()
                .zip(&case.right)
                .filter(|(_, r)| **r)
                .map(|(p, _)| p)
                .sum();
            if mass <= 0.0 {
                continue;
            }
            value += scale * mass.max(1e-300).ln();
            // E_p[f], E_{p|A}[f] and the second moments.
            let mut mean_all = Vector::zeros();
            let mut mean_right = Vector::zeros();
            let mut second_all = Matrix::zeros();
            let mut second_right = Matrix::zeros();
            for ((f, pr), right) in case.features.iter().zip(&p).zip(&case.right) {
                let x = Vector::from_row_slice(&f.0);
                let outer = x * x.transpose();
                mean_all += *pr * x;
                second_all += *pr * outer;
                if *right {
                    let q = pr / mass;
                    mean_right += q * x;
                    second_right += q * outer;
                }
            }
            grad += scale * (mean_right - mean_all);
            let cov_right = second_right - mean_right * mean_right.transpose();
            let cov_all = second_all - mean_all * mean_all.transpose();
            hess += scale * (cov_right - cov_all);
        }
    }
    let prior = Vector::from_row_slice(&Feature::prior_weights());
    let wv = Vector::from_row_slice(w) - prior;
    value -= ridge * wv.norm_squared();
    grad -= 2.0 * ridge * wv;
    hess -= 2.0 * ridge * Matrix::identity();
    (value, grad, hess)
}

/// Fitted weights and the objective they reach.
#[derive(Debug, Clone)]
pub struct Fitted {
    /// One weight a feature.
    pub weights: Features,
    /// Mean log-likelihood of a right receptacle (ridge included).
    pub objective: f64,
    /// Newton steps taken.
    pub steps: usize,
}

/// Fits the weights on groups of cases, starting from each feature's prior weight
/// ([`Feature::prior_weight`]). Features `mask` leaves out are held at zero (how a
/// feature is measured by leaving it out).
pub fn fit(groups: &[Group<Case>], mask: &FeatureMask) -> Fitted {
    let free: Vec<usize> = (0..N_FEATURES).filter(|&i| mask.uses_index(i)).collect();
    let solver = Newton {
        improvement: 1e-10,
        gradient_norm: 1e-8,
    };
    let start: Vec<f64> = Feature::prior_weights()
        .iter()
        .enumerate()
        .map(|(i, &w)| if mask.uses_index(i) { w } else { 0.0 })
        .collect();
    let (w, objective, steps) = solver.maximize(start, &free, |w| {
        let (value, grad, hess) = evaluate(groups, w, RIDGE);
        (
            value,
            DVector::from_column_slice(grad.as_slice()),
            DMatrix::from_column_slice(N_FEATURES, N_FEATURES, hess.as_slice()),
        )
    });
    Fitted {
        weights: Features(std::array::from_fn(|i| w[i])),
        objective,
        steps,
    }
}

/// One table object placed for a home: the evidence logit of every receptacle (held
/// fixed), its memory features, and which receptacles are right.
#[derive(Debug, Clone)]
pub struct MemoryCase {
    /// The evidence weights' logit per receptacle.
    pub offset: Vec<f64>,
    /// The memory features per receptacle.
    pub features: Vec<MemoryFeatures>,
    /// Whether each receptacle is right.
    pub right: Vec<bool>,
}

/// Fits the memory features' weights beside fixed evidence logits (the same
/// objective, ridge and solver as [`fit`]). Weights at `non_positive` may only lower a
/// placement and those at `non_negative` only raise one: one the fit gives the wrong
/// sign is held at 0 and the rest fitted again.
pub fn fit_memory(
    groups: &[Group<MemoryCase>],
    non_positive: &[usize],
    non_negative: &[usize],
) -> (MemoryFeatures, f64) {
    let used = used(groups);
    let evaluate = |w: &[f64]| {
        let mut value = 0.0;
        let mut grad = DVector::zeros(N_MEMORY);
        let mut hess = DMatrix::zeros(N_MEMORY, N_MEMORY);
        for (scale, group) in &used {
            for case in group.iter() {
                let scores: Vec<f64> = case
                    .offset
                    .iter()
                    .zip(&case.features)
                    .map(|(o, g)| o + g.iter().zip(w).map(|(x, w)| x * w).sum::<f64>())
                    .collect();
                let p = softmax(&scores);
                let mass: f64 = p
                    .iter()
                    .zip(&case.right)
                    .filter(|x| *x.1)
                    .map(|x| x.0)
                    .sum();
                if mass <= 0.0 {
                    continue;
                }
                value += scale * mass.max(1e-300).ln();
                let mut mean_all = DVector::zeros(N_MEMORY);
                let mut mean_right = DVector::zeros(N_MEMORY);
                let mut second_all = DMatrix::zeros(N_MEMORY, N_MEMORY);
                let mut second_right = DMatrix::zeros(N_MEMORY, N_MEMORY);
                for ((g, pr), right) in case.features.iter().zip(&p).zip(&case.right) {
                    let x = DVector::from_row_slice(g);
                    let outer = &x * x.transpose();
                    mean_all += *pr * &x;
                    second_all += *pr * &outer;
                    if *right {
                        let q = pr / mass;
                        mean_right += q * &x;
                        second_right += q * &outer;
                    }
                }
                grad += *scale * (&mean_right - &mean_all);
                let cov_right = second_right - &mean_right * mean_right.transpose();
                let cov_all = second_all - &mean_all * mean_all.transpose();
                hess += *scale * (cov_right - cov_all);
            }
        }
        let wv = DVector::from_row_slice(w);
        value -= RIDGE * wv.norm_squared();
        grad -= 2.0 * RIDGE * &wv;
        hess -= 2.0 * RIDGE * DMatrix::identity(N_MEMORY, N_MEMORY);
        (value, grad, hess)
    };
    let solver = Newton {
        improvement: 1e-10,
        gradient_norm: 1e-8,
    };
    let mut free: Vec<usize> = (0..N_MEMORY).collect();
    loop {
        let (w, objective, _) = solver.maximize(vec![0.0; N_MEMORY], &free, evaluate);
        let wrong: Vec<usize> = non_positive
            .iter()
            .filter(|i| w[**i] > 0.0)
            .chain(non_negative.iter().filter(|i| w[**i] < 0.0))
            .copied()
            .filter(|i| free.contains(i))
            .collect();
        if wrong.is_empty() {
            return (std::array::from_fn(|i| w[i]), objective);
        }
        free.retain(|i| !wrong.contains(i));
    }
}

/// Damped Newton ascent with backtracking, shared by both fits: the direction solves
/// −H d = g on the free coordinates (the gradient itself where −H is not positive
/// definite), halved until the objective rises. Written here because the problems are
/// tiny (at most 16 weights) and nalgebra's Cholesky is all they need.
struct Newton {
    /// A step that raises the objective by less than this is the last.
    improvement: f64,
    /// A gradient whose norm is below this ends the ascent.
    gradient_norm: f64,
}

impl Newton {
    /// Maximizes `f` (value, gradient, Hessian at a point) from `w` over the
    /// coordinates in `free`; the others stay as they are. Returns the point, its value
    /// and the steps taken.
    fn maximize(
        &self,
        mut w: Vec<f64>,
        free: &[usize],
        f: impl Fn(&[f64]) -> (f64, DVector<f64>, DMatrix<f64>),
    ) -> (Vec<f64>, f64, usize) {
        let (mut value, _, _) = f(&w);
        let mut steps = 0;
        for _ in 0..100 {
            let (_, grad, hess) = f(&w);
            let g = DVector::from_iterator(free.len(), free.iter().map(|&i| grad[i]));
            let h = DMatrix::from_fn(free.len(), free.len(), |a, b| hess[(free[a], free[b])]);
            let direction = (-h)
                .cholesky()
                .map(|c| c.solve(&g))
                .unwrap_or_else(|| g.clone());
            let mut step = 1.0;
            let mut improved = false;
            while step > 1e-6 {
                let mut trial = w.clone();
                for (k, &i) in free.iter().enumerate() {
                    trial[i] += step * direction[k];
                }
                let (v, _, _) = f(&trial);
                if v > value {
                    improved = v - value > self.improvement;
                    w = trial;
                    value = v;
                    break;
                }
                step *= 0.5;
            }
            steps += 1;
            if !improved || g.norm() < self.gradient_norm {
                break;
            }
        }
        (w, value, steps)
    }
}

/// One placement for recalibration: its probability, whether it was right, and the
/// number of places in its scene.
#[derive(Debug, Clone, Copy)]
pub struct Outcome {
    /// The probability given.
    pub probability: f64,
    /// Whether the placement was right.
    pub right: bool,
    /// Distinct places in the scene.
    pub places: usize,
    /// Whether the chosen receptacle held nothing.
    pub empty: bool,
}

/// Fits [`crate::Calibration`] by logistic regression of rightness on the log-odds and
/// the log of the number of places and emptiness, each group weighing the same
/// (Newton, 5 × 5).
pub fn fit_calibration(groups: &[Group<Outcome>]) -> crate::Calibration {
    let used = used(groups);
    let row = |o: &Outcome| {
        let p = o.probability.clamp(1e-9, 1.0 - 1e-9);
        let z = (p / (1.0 - p)).ln();
        let places = crate::log_places(o.places);
        nalgebra::Vector5::new(z, 1.0, places, f64::from(u8::from(o.empty)), z * places)
    };
    let objective = |w: &nalgebra::Vector5<f64>| -> f64 {
        let mut v = 0.0;
        for (scale, g) in &used {
            for o in g.iter() {
                let z = w.dot(&row(o));
                // log σ(±z) = −softplus(∓z), computed stably.
                let t = if o.right { -z } else { z };
                v -= scale * (t.max(0.0) + (-t.abs()).exp().ln_1p());
            }
        }
        v - RIDGE * (w - nalgebra::Vector5::new(1.0, 0.0, 0.0, 0.0, 0.0)).norm_squared()
    };
    let derivatives = |w: &nalgebra::Vector5<f64>| {
        let mut grad = nalgebra::Vector5::zeros();
        let mut hess = nalgebra::Matrix5::zeros();
        for (scale, g) in &used {
            for o in g.iter() {
                let x = row(o);
                let q = 1.0 / (1.0 + (-w.dot(&x)).exp());
                grad += scale * (f64::from(u8::from(o.right)) - q) * x;
                hess -= scale * q * (1.0 - q) * x * x.transpose();
            }
        }
        (grad, hess)
    };
    let solver = Newton {
        improvement: 1e-12,
        gradient_norm: 0.0,
    };
    let (w, _, _) = solver.maximize(vec![1.0, 0.0, 0.0, 0.0, 0.0], &[0, 1, 2, 3, 4], |w| {
        let w = nalgebra::Vector5::from_column_slice(w);
        let (grad, hess) = derivatives(&w);
        (
            objective(&w),
            DVector::from_column_slice(grad.as_slice()),
            DMatrix::from_column_slice(5, 5, hess.as_slice()),
        )
    });
    crate::Calibration {
        slope: w[0],
        offset: w[1],
        per_log_places: w[2],
        if_empty: w[3],
        slope_per_log_places: w[4],
        most_places: used
            .iter()
            .flat_map(|(_, g)| g.iter().map(|o| o.places))
            .max(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Cases where feature 1 decides: the fit must weigh it positively and place right.
    #[test]
    fn the_fit_finds_the_feature_that_separates_right_from_wrong() {
        let mut cases = Vec::new();
        for i in 0..50 {
            let good = 0.5 + 0.01 * f64::from(i % 7);
            let bad = 0.45 - 0.01 * f64::from(i % 5);
            let mut a = [0.0; N_FEATURES];
            let mut b = [0.0; N_FEATURES];
            a[1] = good;
            b[1] = bad;
            // Feature 5 is noise, the same for both.
            a[5] = 0.3;
            b[5] = 0.3;
            let (features, right) = if i % 2 == 0 {
                (vec![Features(a), Features(b)], vec![true, false])
            } else {
                (vec![Features(b), Features(a)], vec![false, true])
            };
            cases.push(Case { features, right });
        }
        let fitted = fit(
            &[Group {
                share: 1.0,
                items: cases,
            }],
            &FeatureMask::ALL,
        );
        assert!(fitted.weights.0[1] > 10.0, "{:?}", fitted.weights);
        assert!(fitted.weights.0[5].abs() < 1e-6, "{:?}", fitted.weights);
        // The ridge keeps the weight finite, so the fit stops short of certainty.
        assert!(fitted.objective > (0.8f64).ln(), "{}", fitted.objective);
    }

    /// A feature no case tells apart stays at its prior weight (the votes' log share at
    /// 1, the rest at 0), and at 0 when the mask leaves it out.
    #[test]
    fn a_feature_the_cases_do_not_inform_keeps_its_prior_weight() {
        let cases: Vec<Case> = (0..20)
            .map(|i| {
                let mut a = [0.0; N_FEATURES];
                a[Feature::TopTwo.index()] = 0.6 + 0.01 * f64::from(i % 3);
                let b = [0.0; N_FEATURES];
                Case {
                    features: vec![Features(a), Features(b)],
                    right: vec![i % 4 != 0, i % 4 == 0],
                }
            })
            .collect();
        let groups = [Group {
            share: 1.0,
            items: cases,
        }];
        let votes = Feature::VotesLogShare.index();
        let fitted = fit(&groups, &FeatureMask::ALL);
        assert_eq!(Feature::VotesLogShare.prior_weight(), 1.0);
        assert!(
            (fitted.weights.0[votes] - 1.0).abs() < 1e-9,
            "{:?}",
            fitted.weights
        );
        assert!(fitted.weights.0[Feature::TopTwo.index()] > 0.0);
        let without = fit(
            &groups,
            &FeatureMask::ALL.without(&[Feature::VotesLogShare]),
        );
        assert_eq!(without.weights.0[votes], 0.0);
    }

    /// Placements said to be 90 % sure that are right half the time: the recalibrated
    /// probability must come down to about a half.
    #[test]
    fn overconfident_placements_are_brought_down() {
        let outcomes: Vec<Outcome> = (0..400)
            .map(|i| Outcome {
                probability: if i % 3 == 0 { 0.9 } else { 0.6 },
                right: i % 2 == 0,
                places: 10,
                empty: false,
            })
            .collect();
        let c = fit_calibration(&[Group {
            share: 1.0,
            items: outcomes,
        }]);
        let p = c.apply(0.9, 10, false);
        assert!((p - 0.5).abs() < 0.05, "{p} {c:?}");
    }

    #[test]
    fn the_recalibration_is_not_extrapolated_past_the_largest_scene_it_saw() {
        let outcomes: Vec<Outcome> = (0..300)
            .map(|i| Outcome {
                probability: 0.7,
                right: i % 4 != 0,
                places: [3, 6, 12][i % 3],
                empty: false,
            })
            .collect();
        let c = fit_calibration(&[Group {
            share: 1.0,
            items: outcomes,
        }]);
        assert_eq!(c.most_places, Some(12));
        let sharp = crate::Calibration {
            slope_per_log_places: 0.5,
            most_places: Some(12),
            ..crate::Calibration::default()
        };
        // A house of 60 places counts as 12; below 12 the places still count.
        assert_eq!(sharp.apply(0.8, 60, false), sharp.apply(0.8, 12, false));
        assert!(sharp.apply(0.8, 12, false) > sharp.apply(0.8, 6, false));
        let unbounded = crate::Calibration {
            most_places: None,
            ..sharp
        };
        assert!(unbounded.apply(0.8, 60, false) > sharp.apply(0.8, 60, false));
    }
}
