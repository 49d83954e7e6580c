//! Padded batches of encoded scenes as tensors, and their training labels apart.

use crate::encoding::{EncodedScene, LabelledScene};
use burn::prelude::*;

/// A batch of model inputs: token features with their padding mask and the scenes'
/// initial containers (no goal: that is [`goal_one_hot`]'s, for training).
#[derive(Debug, Clone)]
pub struct Batch {
    /// `[B, N, F]` token features, zero-padded.
    pub features: Tensor<3>,
    /// `[B, N]`, true at padding.
    pub pad: Tensor<2, Bool>,
    /// `[B, N]`, 1 at real tokens.
    pub valid: Tensor<2>,
    /// `[B, N]`, 1 at tokens on the table.
    pub table: Tensor<2>,
    /// `[B, K, N]`, 1 where token n is in initial container k (placeholders included).
    pub membership: Tensor<3>,
    /// `[B, K]`, 1 for the scene's containers (k may be less than K).
    pub container_valid: Tensor<2>,
    /// `[B, N, N, R]` pair relations, zero at padding, when the scenes carry them.
    pub relations: Option<Tensor<4>>,
}

/// `[B, N, K]` one-hot goal container of each real token of labelled scenes, padded to
/// the `[B, N]` tokens and `K` containers of their [`collate`]d inputs.
pub fn goal_one_hot(scenes: &[&LabelledScene], n: usize, k: usize, device: &Device) -> Tensor<3> {
    let b = scenes.len();
    let mut goal = vec![0f32; b * n * k];
    for (i, s) in scenes.iter().enumerate() {
        for (t, &g) in s.goal.iter().enumerate() {
            goal[(i * n + t) * k + g - 1] = 1.0;
        }
    }
    Tensor::<3>::from_data(TensorData::new(goal, [b, n, k]), device)
}

/// Pads and stacks scenes.
pub fn collate(scenes: &[&EncodedScene], device: &Device) -> Batch {
    let b = scenes.len();
    let n = scenes.iter().map(|s| s.len()).max().unwrap_or(0).max(1);
    let k = scenes
        .iter()
        .map(|s| s.num_containers)
        .max()
        .unwrap_or(0)
        .max(1);
    let f = scenes.first().map_or(1, |s| s.dim);
    let mut features = vec![0f32; b * n * f];
    let mut pad = vec![true; b * n];
    let mut valid = vec![0f32; b * n];
    let mut table = vec![0f32; b * n];
    let mut membership = vec![0f32; b * k * n];
    let mut container_valid = vec![0f32; b * k];
    let with_relations = scenes.iter().all(|s| s.relations.is_some()) && !scenes.is_empty();
    let r = crate::encoding::RELATION_DIM;
    let mut relations = vec![0f32; if with_relations { b * n * n * r } else { 0 }];
    for (i, s) in scenes.iter().enumerate() {
        let len = s.len();
        features[i * n * f..(i * n + len) * f].copy_from_slice(&s.features);
        for t in 0..len {
            pad[i * n + t] = false;
            valid[i * n + t] = 1.0;
            match s.container[t] {
                0 => table[i * n + t] = 1.0,
                c => membership[(i * k + c - 1) * n + t] = 1.0,
            }
        }
        container_valid[i * k..i * k + s.num_containers].fill(1.0);
        if let (true, Some(rel)) = (with_relations, &s.relations) {
            for t in 0..len {
                let dst = ((i * n + t) * n) * r;
                relations[dst..dst + len * r].copy_from_slice(&rel[t * len * r..(t + 1) * len * r]);
            }
        }
    }
    let t3 =
        |v: Vec<f32>, shape: [usize; 3]| Tensor::<3>::from_data(TensorData::new(v, shape), device);
    let t2 =
        |v: Vec<f32>, shape: [usize; 2]| Tensor::<2>::from_data(TensorData::new(v, shape), device);
    Batch {
        features: t3(features, [b, n, f]),
        pad: Tensor::<2, Bool>::from_data(TensorData::new(pad, [b, n]), device),
        valid: t2(valid, [b, n]),
        table: t2(table, [b, n]),
        membership: t3(membership, [b, k, n]),
        container_valid: t2(container_valid, [b, k]),
        relations: with_relations
            .then(|| Tensor::<4>::from_data(TensorData::new(relations, [b, n, n, r]), device)),
    }
}
