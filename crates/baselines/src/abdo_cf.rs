//! Abdo-CF (Abdo et al. 2016), as docs/spec.md §7 describes it.
//!
//! A ratings matrix has one row per unordered pair of training categories (self-pairs
//! included) and one column per schema: from the training goal scenes a pair rates 1 if
//! it shares a container, 0 if it is split across containers, and is unknown when it is
//! seen both ways or never. A biased matrix factorisation
//! `r(pair, schema) = b_pair + b_schema + s_pair · t_schema` is fitted to the known
//! entries; to place, the scene's objects are split by spectral clustering of the
//! affinity `exp(10·r / std(r)) + 1e-6` into the scene's number of containers, with the
//! true schema given. [`Variant::Context`] instead keeps the objects already placed and
//! puts each table object into the container whose contents it rates highest.

use crate::BaselineError;
use consor_dataset::{write_atomic, Example};
use consor_eval::EvalError;
use consor_knowledge::{Knowledge, ObjectId, Split};
use consor_scene::{Scene, SceneError, Schema};
use linfa::traits::{Fit, Predict};
use linfa::DatasetBase;
use linfa_clustering::KMeans;
use nalgebra::DMatrix;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::path::Path;

/// Identifies a model file.
pub const FORMAT: &str = "consor-abdo-cf";
/// The model file format this crate reads and writes.
pub const FORMAT_VERSION: u32 = 1;

/// Sharpness of the affinity kernel (the published value).
const BETA: f64 = 10.0;
/// Added to every affinity (the published value).
const EPS: f64 = 1e-6;
/// A table object's score for an empty container in [`Variant::Context`]: halfway
/// between "always together" (1) and "always apart" (0).
const EMPTY_CONTAINER_RATING: f64 = 0.5;

/// The settings of the matrix factorisation (defaults: docs/spec.md §7).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FitConfig {
    /// Width of the pair and schema vectors (3).
    pub hidden: usize,
    /// Adam learning rate (1e-2).
    pub learning_rate: f64,
    /// L2 weight on the parameters of the known entries (1e-2).
    pub l2: f64,
    /// Stop when the squared error drops by less than this fraction (1e-3).
    pub tolerance: f64,
    /// Stop after this many steps in any case.
    pub max_steps: usize,
    /// Seed of the initialisation and of the clustering.
    pub seed: u64,
}

impl Default for FitConfig {
    fn default() -> Self {
        FitConfig {
            hidden: 3,
            learning_rate: 1e-2,
            l2: 1e-2,
            tolerance: 1e-3,
            max_steps: 100_000,
            seed: 1,
        }
    }
}

/// The ratings matrix built from goal scenes.
#[derive(Debug, Clone, PartialEq)]
pub struct Ratings {
    categories: Vec<ObjectId>,
    /// `values[pair][schema column]`: 1, 0 or unknown.
    values: Vec<[Option<f64>; 4]>,
    /// Entries seen both together and apart.
    pub conflicting: usize,
    /// Entries never seen.
    pub missing: usize,
}

fn column(s: Schema) -> usize {
    Schema::ALL.iter().position(|&x| x == s).unwrap_or(0)
}

/// Row of the unordered pair `(i, j)` among `n` categories, self-pairs included.
fn pair_row(i: usize, j: usize, n: usize) -> usize {
    let (i, j) = if i <= j { (i, j) } else { (j, i) };
    i * n - i * (i + 1) / 2 + j
}

impl Ratings {
    /// The ratings of the pairs of `categories` in these goal scenes.
    pub fn from_goals<'a>(
        categories: Vec<ObjectId>,
        goals: impl IntoIterator<Item = (Schema, &'a Scene)>,
    ) -> Ratings {
        let n = categories.len();
        let index: HashMap<ObjectId, usize> = categories
            .iter()
            .enumerate()
            .map(|(i, &c)| (c, i))
            .collect();
        let rows = n * (n + 1) / 2;
        let mut together = vec![[false; 4]; rows];
        let mut apart = vec![[false; 4]; rows];
        for (schema, goal) in goals {
            let col = column(schema);
            let groups: Vec<Vec<usize>> = goal
                .containers()
                .iter()
                .map(|c| c.iter().filter_map(|o| index.get(o).copied()).collect())
                .collect();
            for (gi, g) in groups.iter().enumerate() {
                for (a, &x) in g.iter().enumerate() {
                    for &y in &g[a + 1..] {
                        together[pair_row(x, y, n)][col] = true;
                    }
                    for h in &groups[gi + 1..] {
                        for &y in h {
                            apart[pair_row(x, y, n)][col] = true;
                        }
                    }
                }
            }
        }
        let (mut conflicting, mut missing) = (0, 0);
        let values = together
            .iter()
            .zip(&apart)
            .map(|(t, a)| {
                let mut row = [None; 4];
                for c in 0..4 {
                    row[c] = match (t[c], a[c]) {
                        (true, false) => Some(1.0),
                        (false, true) => Some(0.0),
                        (true, true) => {
                            conflicting += 1;
                            None
                        }
                        (false, false) => {
                            missing += 1;
                            None
                        }
                    };
                }
                row
            })
            .collect();
        Ratings {
            categories,
            values,
            conflicting,
            missing,
        }
    }

    /// Number of known entries.
    pub fn known(&self) -> usize {
        self.values.iter().flatten().filter(|v| v.is_some()).count()
    }

    /// Number of pair rows (406 for the 28 training categories).
    pub fn pairs(&self) -> usize {
        self.values.len()
    }
}

/// How the fit ended.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FitSummary {
    /// Adam steps taken.
    pub steps: usize,
    /// Squared error on the known entries before the first step.
    pub initial_squared_error: f64,
    /// Squared error on the known entries at the end.
    pub final_squared_error: f64,
    /// Known entries of the ratings matrix.
    pub known_entries: usize,
    /// Entries seen both together and apart (unknown).
    pub conflicting_entries: usize,
    /// Entries never seen (unknown).
    pub missing_entries: usize,
    /// Training goal scenes used.
    pub goal_scenes: usize,
}

/// A fitted Abdo-CF model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AbdoCf {
    /// [`FORMAT`].
    pub format: String,
    /// [`FORMAT_VERSION`].
    pub format_version: u32,
    /// The training categories, by canonical name; pairs are rows in this order.
    pub categories: Vec<String>,
    /// Schema columns, in [`Schema::ALL`] order.
    pub schemas: Vec<String>,
    /// Settings of the fit.
    pub config: FitConfig,
    /// `b_pair`.
    pub pair_bias: Vec<f64>,
    /// `b_schema`.
    pub schema_bias: Vec<f64>,
    /// `s_pair`, `pairs × hidden`.
    pub pair_factors: Vec<Vec<f64>>,
    /// `t_schema`, `4 × hidden`.
    pub schema_factors: Vec<Vec<f64>>,
    /// How the fit ended.
    pub fit: FitSummary,
    #[serde(skip)]
    index: HashMap<ObjectId, usize>,
}

/// Flat parameter layout: pair biases, schema biases, pair factors, schema factors.
struct Layout {
    pairs: usize,
    hidden: usize,
}

impl Layout {
    fn len(&self) -> usize {
        self.pairs + 4 + (self.pairs + 4) * self.hidden
    }
    fn pair_factor(&self, p: usize) -> usize {
        self.pairs + 4 + p * self.hidden
    }
    fn schema_factor(&self, s: usize) -> usize {
        self.pairs + 4 + self.pairs * self.hidden + s * self.hidden
    }
    fn predict(&self, w: &[f64], p: usize, s: usize) -> f64 {
        let (a, b) = (self.pair_factor(p), self.schema_factor(s));
        w[p] + w[self.pairs + s] + (0..self.hidden).map(|h| w[a + h] * w[b + h]).sum::<f64>()
    }
}

/// Uniform in ±bound: PyTorch's `kaiming_uniform_(a = √5)`, whose bound is `1/√fan_in`,
/// with the fan-in of the published parameter shapes.
fn init(rng: &mut ChaCha8Rng, fan_in: usize) -> f64 {
    let bound = 1.0 / (fan_in as f64).sqrt();
    rng.gen_range(-bound..bound)
}

impl AbdoCf {
    /// Fits the model to the goal scenes of training examples (each goal scene counted
    /// once), over the knowledge's seen categories.
    pub fn fit(
        knowledge: &Knowledge,
        examples: &[Example],
        config: &FitConfig,
    ) -> Result<AbdoCf, BaselineError> {
        let categories = knowledge.split(Split::Seen);
        let mut goals: HashMap<&str, (Schema, &Scene)> = HashMap::new();
        for e in examples {
            goals.entry(e.goal_key()).or_insert((e.schema, &e.goal));
        }
        if goals.is_empty() {
            return Err(BaselineError::Data("no training goal scenes".into()));
        }
        let mut ordered: Vec<(&str, (Schema, &Scene))> = goals.into_iter().collect();
        ordered.sort_by(|a, b| a.0.cmp(b.0));
        let ratings = Ratings::from_goals(categories.clone(), ordered.iter().map(|(_, g)| *g));
        let mut model = Self::fit_ratings(&ratings, config);
        model.categories = categories
            .iter()
            .map(|&c| knowledge.name(c).to_string())
            .collect();
        model.fit.goal_scenes = ordered.len();
        model.index = categories
            .iter()
            .enumerate()
            .map(|(i, &c)| (c, i))
            .collect();
        Ok(model)
    }

    /// Fits the factorisation to a ratings matrix with Adam: squared error on the known
    /// entries plus `l2/2` times the squared parameters of each known entry, until the
    /// squared error drops by less than `tolerance` (relative) in one step.
    pub fn fit_ratings(ratings: &Ratings, config: &FitConfig) -> AbdoCf {
        let layout = Layout {
            pairs: ratings.pairs(),
            hidden: config.hidden,
        };
        let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
        let mut w = vec![0f64; layout.len()];
        // Shapes of the published parameters: b_pair (P,1), b_schema (1,4),
        // s (hidden,P), t (hidden,4); kaiming's fan-in is the second dimension.
        for (i, x) in w.iter_mut().enumerate() {
            let fan_in = if i < layout.pairs {
                1
            } else if i < layout.pairs + 4 {
                4
            } else if i < layout.schema_factor(0) {
                layout.pairs
            } else {
                4
            };
            *x = init(&mut rng, fan_in);
        }
        let known: Vec<(usize, usize, f64)> = ratings
            .values
            .iter()
            .enumerate()
            .flat_map(|(p, row)| {
                row.iter()
                    .enumerate()
                    .filter_map(move |(s, v)| v.map(|v| (p, s, v)))
            })
            .collect();
        let squared_error = |w: &[f64]| -> f64 {
            known
                .iter()
                .map(|&(p, s, r)| (layout.predict(w, p, s) - r).powi(2))
                .sum()
        };
        let (b1, b2, adam_eps) = (0.9f64, 0.999f64, 1e-8);
        let mut m = vec![0f64; w.len()];
        let mut v = vec![0f64; w.len()];
        let mut grad = vec![0f64; w.len()];
        let initial = squared_error(&w);
        let mut previous = initial;
        let mut steps = 0;
        let lambda = config.l2;
        while steps < config.max_steps {
            grad.iter_mut().for_each(|g| *g = 0.0);
            for &(p, s, r) in &known {
                let e2 = 2.0 * (layout.predict(&w, p, s) - r);
                let (a, b) = (layout.pair_factor(p), layout.schema_factor(s));
                grad[p] += e2 + lambda * w[p];
                grad[layout.pairs + s] += e2 + lambda * w[layout.pairs + s];
                for h in 0..layout.hidden {
                    grad[a + h] += e2 * w[b + h] + lambda * w[a + h];
                    grad[b + h] += e2 * w[a + h] + lambda * w[b + h];
                }
            }
            steps += 1;
            let (c1, c2) = (1.0 - b1.powi(steps as i32), 1.0 - b2.powi(steps as i32));
            for i in 0..w.len() {
                m[i] = b1 * m[i] + (1.0 - b1) * grad[i];
                v[i] = b2 * v[i] + (1.0 - b2) * grad[i] * grad[i];
                w[i] -= config.learning_rate * (m[i] / c1) / ((v[i] / c2).sqrt() + adam_eps);
            }
            let current = squared_error(&w);
            let drop = if previous > 0.0 {
                (previous - current) / previous
            } else {
                0.0
            };
            previous = current;
            if drop < config.tolerance {
                break;
            }
        }
        let h = layout.hidden;
        AbdoCf {
            format: FORMAT.into(),
            format_version: FORMAT_VERSION,
            categories: Vec::new(),
            schemas: Schema::ALL.iter().map(|s| s.name().to_string()).collect(),
            config: config.clone(),
            pair_bias: w[..layout.pairs].to_vec(),
            schema_bias: w[layout.pairs..layout.pairs + 4].to_vec(),
            pair_factors: (0..layout.pairs)
                .map(|p| w[layout.pair_factor(p)..layout.pair_factor(p) + h].to_vec())
                .collect(),
            schema_factors: (0..4)
                .map(|s| w[layout.schema_factor(s)..layout.schema_factor(s) + h].to_vec())
                .collect(),
            fit: FitSummary {
                steps,
                initial_squared_error: initial,
                final_squared_error: previous,
                known_entries: known.len(),
                conflicting_entries: ratings.conflicting,
                missing_entries: ratings.missing,
                goal_scenes: 0,
            },
            index: ratings
                .categories
                .iter()
                .enumerate()
                .map(|(i, &c)| (c, i))
                .collect(),
        }
    }

    /// The predicted rating of two categories under a schema; `None` for a category
    /// the model was not trained on.
    pub fn rating(&self, a: ObjectId, b: ObjectId, schema: Schema) -> Option<f64> {
        let n = self.categories.len();
        let (i, j) = (*self.index.get(&a)?, *self.index.get(&b)?);
        let p = pair_row(i, j, n);
        let s = column(schema);
        Some(
            self.pair_bias[p]
                + self.schema_bias[s]
                + self.pair_factors[p]
                    .iter()
                    .zip(&self.schema_factors[s])
                    .map(|(x, y)| x * y)
                    .sum::<f64>(),
        )
    }

    /// Checks that every object of these examples is a training category.
    pub fn check(&self, knowledge: &Knowledge, examples: &[Example]) -> Result<(), BaselineError> {
        for e in examples {
            if let Some(o) = e
                .initial
                .objects()
                .iter()
                .find(|o| !self.index.contains_key(o))
            {
                return Err(BaselineError::UnknownCategory {
                    method: "abdo-cf",
                    name: knowledge.name(*o).to_string(),
                    known: self.categories.len(),
                });
            }
        }
        Ok(())
    }

    /// Writes the model as JSON, atomically.
    pub fn save(&self, path: &Path) -> Result<(), BaselineError> {
        let mut text = serde_json::to_string_pretty(self).map_err(|e| BaselineError::Invalid {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        text.push('\n');
        write_atomic(path, text.as_bytes())?;
        Ok(())
    }

    /// Reads a model written by [`AbdoCf::save`].
    pub fn load(knowledge: &Knowledge, path: &Path) -> Result<AbdoCf, BaselineError> {
        let text = std::fs::read_to_string(path).map_err(|e| BaselineError::io(path, e))?;
        let mut model: AbdoCf =
            serde_json::from_str(&text).map_err(|e| BaselineError::json(path, &e))?;
        let invalid = |message: String| BaselineError::Invalid {
            path: path.to_path_buf(),
            message,
        };
        if model.format != FORMAT {
            return Err(invalid(format!(
                "not an Abdo-CF model (format '{}', expected '{FORMAT}')",
                model.format
            )));
        }
        if model.format_version != FORMAT_VERSION {
            return Err(invalid(format!(
                "format version {} (this consor reads {FORMAT_VERSION})",
                model.format_version
            )));
        }
        let n = model.categories.len();
        let pairs = n * (n + 1) / 2;
        let h = model.config.hidden;
        if model.pair_bias.len() != pairs
            || model.pair_factors.len() != pairs
            || model.schema_bias.len() != 4
            || model.schema_factors.len() != 4
            || model
                .pair_factors
                .iter()
                .chain(&model.schema_factors)
                .any(|f| f.len() != h)
        {
            return Err(invalid(format!(
                "parameter shapes do not fit {n} categories and hidden size {h}"
            )));
        }
        let mut index = HashMap::new();
        for (i, name) in model.categories.iter().enumerate() {
            let id = knowledge
                .lookup(name)
                .map_err(|e| invalid(format!("category {i}: {e}")))?;
            index.insert(id, i);
        }
        model.index = index;
        Ok(model)
    }
}

/// Which Abdo-CF placement.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Variant {
    /// The published one: cluster all the scene's objects, ignoring where they are.
    Published,
    /// Keep the objects already placed; each table object goes to the container with
    /// the highest mean rating to its contents.
    Context,
}

/// Abdo-CF as an evaluation method (the true schema is taken from each example).
pub struct AbdoCfMethod<'a> {
    /// The fitted model.
    pub model: &'a AbdoCf,
    /// Which placement.
    pub variant: Variant,
}

impl AbdoCfMethod<'_> {
    /// The rating of two objects, with the schema's mean for an unknown category.
    fn r(&self, a: ObjectId, b: ObjectId, schema: Schema) -> f64 {
        self.model.rating(a, b, schema).unwrap_or_else(|| {
            let s = column(schema);
            let mean_pair =
                self.model.pair_bias.iter().sum::<f64>() / self.model.pair_bias.len().max(1) as f64;
            mean_pair + self.model.schema_bias[s]
        })
    }

    /// The arrangement of `initial` under `schema`.
    pub fn arrange(&self, initial: &Scene, schema: Schema, seed: u64) -> Result<Scene, SceneError> {
        match self.variant {
            Variant::Published => self.cluster(initial, schema, seed),
            Variant::Context => self.by_context(initial, schema),
        }
    }

    fn cluster(&self, initial: &Scene, schema: Schema, seed: u64) -> Result<Scene, SceneError> {
        let objects = initial.objects();
        let n = objects.len();
        let k = initial.num_containers();
        let mut ratings = DMatrix::<f64>::zeros(n, n);
        for i in 0..n {
            for j in 0..n {
                ratings[(i, j)] = self.r(objects[i], objects[j], schema);
            }
        }
        let mean = ratings.mean();
        let sd = (ratings.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n * n) as f64).sqrt();
        let sd = if sd > 0.0 { sd } else { 1.0 };
        let affinity = ratings.map(|r| (BETA * r / sd).exp() + EPS);
        let labels = spectral_clustering(&affinity, k, seed);
        let mut containers = vec![Vec::new(); k];
        for (o, l) in objects.iter().zip(labels) {
            containers[l.min(k - 1)].push(*o);
        }
        Scene::with_objects(objects.to_vec(), containers, Vec::new())
    }

    fn by_context(&self, initial: &Scene, schema: Schema) -> Result<Scene, SceneError> {
        let targets: Vec<usize> = initial
            .table()
            .iter()
            .map(|&t| {
                let mut best = (f64::NEG_INFINITY, 1);
                for (c, contents) in initial.containers().iter().enumerate() {
                    let score = if contents.is_empty() {
                        EMPTY_CONTAINER_RATING
                    } else {
                        contents.iter().map(|&o| self.r(t, o, schema)).sum::<f64>()
                            / contents.len() as f64
                    };
                    if score > best.0 {
                        best = (score, c + 1);
                    }
                }
                best.1
            })
            .collect();
        initial.place_table_objects(&targets)
    }
}

impl AbdoCfMethod<'_> {
    /// The method's name in results and errors.
    pub fn name(&self) -> String {
        match self.variant {
            Variant::Published => "abdo-cf".into(),
            Variant::Context => "abdo-cf-context".into(),
        }
    }

    /// One predicted scene per example, with every table object placed.
    pub fn predict(&self, examples: &[Example]) -> Result<Vec<Scene>, EvalError> {
        let seed = self.model.config.seed;
        examples
            .iter()
            .enumerate()
            .map(|(i, e)| {
                self.arrange(&e.initial, e.schema, seed)
                    .map_err(|source| EvalError::Failed {
                        method: self.name(),
                        example: i,
                        source: source.into(),
                    })
            })
            .collect()
    }
}

/// Spectral clustering of a precomputed affinity into `k` groups, as scikit-learn's
/// `SpectralClustering(affinity="precomputed", assign_labels="kmeans")`: the
/// eigenvectors of the `k` smallest eigenvalues of the normalised Laplacian (self
/// affinities ignored), each row divided by the square root of its degree, then
/// k-means with 10 restarts. Returns a label in `0..k` per object.
pub fn spectral_clustering(affinity: &DMatrix<f64>, k: usize, seed: u64) -> Vec<usize> {
    let n = affinity.nrows();
    if k <= 1 || n <= 1 {
        return vec![0; n];
    }
    if k >= n {
        return (0..n).collect();
    }
    let mut a = affinity.clone();
    a.fill_diagonal(0.0);
    let degree: Vec<f64> = (0..n).map(|i| a.row(i).sum()).collect();
    let sqrt_degree: Vec<f64> = degree
        .iter()
        .map(|&d| if d > 0.0 { d.sqrt() } else { 1.0 })
        .collect();
    let laplacian = DMatrix::from_fn(n, n, |i, j| {
        let m = a[(i, j)] / (sqrt_degree[i] * sqrt_degree[j]);
        if i == j {
            if degree[i] > 0.0 {
                1.0 - m
            } else {
                0.0
            }
        } else {
            -m
        }
    });
    let eigen = laplacian.symmetric_eigen();
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&x, &y| eigen.eigenvalues[x].total_cmp(&eigen.eigenvalues[y]));
    let embedding = ndarray::Array2::from_shape_fn((n, k), |(i, c)| {
        eigen.eigenvectors[(i, order[c])] / sqrt_degree[i]
    });
    let dataset = DatasetBase::from(embedding.clone());
    match KMeans::params_with_rng(k, ChaCha8Rng::seed_from_u64(seed))
        .n_runs(10)
        .max_n_iterations(300)
        .tolerance(1e-4)
        .fit(&dataset)
    {
        Ok(model) => model.predict(&embedding).to_vec(),
        Err(_) => (0..n).map(|i| i % k).collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::pair_row;

    #[test]
    fn pair_rows_enumerate_unordered_pairs_with_self_pairs() {
        let n = 5;
        let mut expected = 0;
        for i in 0..n {
            for j in i..n {
                assert_eq!(pair_row(i, j, n), expected);
                assert_eq!(pair_row(j, i, n), expected);
                expected += 1;
            }
        }
        assert_eq!(expected, n * (n + 1) / 2);
    }
}
