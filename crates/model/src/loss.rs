//! The training objectives, each one batched tensor expression over the whole batch.

use crate::batch::Batch;
use crate::config::{LossKind, TrainConfig};
use burn::prelude::*;
use burn::tensor::activation::{log_softmax, relu};

/// Cosine similarity of every token to every container centroid of the initial scene,
/// `[B, N, K]`, with `-1e4` for containers a scene does not have.
pub fn centroid_similarity(emb: &Tensor<3>, batch: &Batch) -> Tensor<3> {
    let counts = batch.membership.clone().sum_dim(2).clamp_min(1.0); // [B, K, 1]
    let centroids = batch.membership.clone().matmul(emb.clone()) / counts; // [B, K, D]
                                                                           // sqrt(x + ε): the gradient of sqrt at 0 (padded containers) would be NaN.
    let norm = (centroids.clone().powf_scalar(2.0).sum_dim(2) + 1e-12).sqrt();
    let centroids = centroids / norm;
    let sim = emb.clone().matmul(centroids.swap_dims(1, 2)); // [B, N, K]
    let invalid = (batch.container_valid.clone().neg() + 1.0).unsqueeze_dim::<3>(1) * -1e4;
    sim + invalid
}

/// Prototype loss: cross-entropy of each table object's softmax over the container
/// centroids (cosine / temperature) against its goal container; mean over table objects.
pub fn prototype_loss(
    emb: &Tensor<3>,
    batch: &Batch,
    goal: Tensor<3>,
    temperature: f64,
) -> Tensor<1> {
    let logp = log_softmax(centroid_similarity(emb, batch) / temperature, 2);
    let per_token = (logp * goal).sum_dim(2).squeeze_dim::<2>(2).neg() * batch.table.clone();
    per_token.sum() / batch.table.clone().sum().clamp_min(1.0)
}

/// Triplet margin loss of the paper over all (anchor, positive, negative) triplets of
/// each scene, Euclidean distance between unit embeddings; the mean of the non-zero
/// losses.
pub fn triplet_loss(emb: &Tensor<3>, batch: &Batch, goal: Tensor<3>, margin: f64) -> Tensor<1> {
    // goal: [B, N, K]
    let [_, n, _] = emb.dims();
    let device = emb.device();
    let gram = emb.clone().matmul(emb.clone().swap_dims(1, 2)); // [B, N, N]
    let dist = (gram.neg() * 2.0 + 2.0).clamp_min(1e-8).sqrt();
    let valid = batch.valid.clone();
    let pair = valid.clone().unsqueeze_dim::<3>(2) * valid.unsqueeze_dim::<3>(1); // [B, N, N]
    let same_group = goal.clone().matmul(goal.swap_dims(1, 2)); // [B, N, N]
    let eye = Tensor::<2>::eye(n, &device).unsqueeze_dim::<3>(0);
    let positive = (same_group.clone() - eye).clamp_min(0.0) * pair.clone();
    let negative = (pair - same_group).clamp_min(0.0);
    // [B, a, p, 1] - [B, a, 1, n]
    let d_ap = dist.clone().unsqueeze_dim::<4>(3);
    let d_an = dist.unsqueeze_dim::<4>(2);
    let mask = positive.unsqueeze_dim::<4>(3) * negative.unsqueeze_dim::<4>(2);
    let losses = relu(d_ap - d_an + margin) * mask;
    let nonzero = losses
        .clone()
        .greater_elem(1e-12)
        .float()
        .sum()
        .clamp_min(1.0);
    losses.sum() / nonzero
}

/// The training objective a configuration asks for, against `[B, N, K]` one-hot goals
/// ([`crate::batch::goal_one_hot`]).
pub fn objective(
    config: &TrainConfig,
    emb: &Tensor<3>,
    batch: &Batch,
    goal: Tensor<3>,
) -> Tensor<1> {
    match config.loss {
        LossKind::Prototype => prototype_loss(emb, batch, goal, config.temperature),
        LossKind::Triplet => triplet_loss(emb, batch, goal, config.margin),
    }
}
