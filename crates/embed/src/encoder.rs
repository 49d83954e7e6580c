//! The two encoders consor runs, as one Transformer encoder read from either
//! checkpoint:
//! - all-MiniLM-L6-v2: BERT (absolute positions from 0, token type 0 for every token);
//! - all-mpnet-base-v2: MPNet (Song et al., 2020), a BERT-like encoder whose attention
//!   adds a relative-position bias shared by all layers (T5's bucketed distances), with
//!   RoBERTa's positions (counted from the pad id + 1) and no token types.
//!
//! candle-transformers has no MPNet, and its BERT would run the products through a
//! general GEMM that repacks every weight on every call (see [`crate::dense`]); so the
//! layers are written here after the reference implementations (Hugging Face
//! `modeling_bert.py` and `modeling_mpnet.py`), reading the sentence-transformers
//! checkpoints' tensor names.

use crate::dense::Dense;
use crate::EmbedError;
use candle_core::{Device, Tensor, D};
use half::f16;
use std::borrow::Cow;
use std::collections::HashMap;

/// Which checkpoint layout the tensors follow.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Architecture {
    /// `encoder.layer.N.attention.self.query`, token types, positions from 0.
    Bert,
    /// `encoder.layer.N.attention.attn.q`, relative bias, positions from pad + 1.
    MpNet,
}

/// The encoder's shape, from the checkpoint's `config.json`.
#[derive(Debug, Clone, serde::Deserialize)]
pub(crate) struct EncoderConfig {
    pub hidden_size: usize,
    pub num_hidden_layers: usize,
    pub num_attention_heads: usize,
    pub layer_norm_eps: f64,
    pub max_position_embeddings: usize,
    #[serde(default)]
    pub relative_attention_num_buckets: usize,
    pub pad_token_id: u32,
    pub vocab_size: usize,
    pub hidden_act: String,
}

/// Longest relative distance with a bucket of its own scale (MPNet's `max_distance`).
const MAX_DISTANCE: usize = 128;

struct Norm {
    weight: Tensor,
    bias: Tensor,
    eps: f32,
}

impl Norm {
    fn forward(&self, x: &Tensor) -> candle_core::Result<Tensor> {
        candle_nn::ops::layer_norm(x, &self.weight, &self.bias, self.eps)
    }
}

struct Layer {
    /// Query, key and value in one product.
    qkv: Dense,
    output: Dense,
    attention_norm: Norm,
    intermediate: Dense,
    feed_forward: Dense,
    output_norm: Norm,
}

/// The encoder with its embedding layer, but for the word table (which the caller
/// gathers, so that it can stay f16).
pub(crate) struct Encoder {
    config: EncoderConfig,
    /// Position embeddings, with BERT's token-type-0 row already added.
    positions: Tensor,
    /// The position of the first token (0 for BERT, pad + 1 for MPNet).
    first_position: usize,
    embedding_norm: Norm,
    /// `buckets × heads` (MPNet only).
    relative_bias: Option<Vec<f32>>,
    layers: Vec<Layer>,
}

impl Encoder {
    /// Builds the encoder from the checkpoint's tensors (word table left out).
    pub fn load(
        architecture: Architecture,
        config: EncoderConfig,
        file: &safetensors::SafeTensors<'static>,
        tensors: &mut HashMap<String, Tensor>,
    ) -> Result<Encoder, EmbedError> {
        if config.hidden_act != "gelu" {
            return Err(EmbedError::Load(format!(
                "activation {:?}; only gelu is implemented",
                config.hidden_act
            )));
        }
        let mut take = |name: &str| {
            tensors
                .remove(name)
                .ok_or_else(|| EmbedError::Load(format!("the weights lack {name}")))
        };
        let eps = config.layer_norm_eps as f32;
        let mut layers = Vec::with_capacity(config.num_hidden_layers);
        for i in 0..config.num_hidden_layers {
            let p = format!("encoder.layer.{i}");
            let [q, k, v, o, attention_norm] = match architecture {
                Architecture::Bert => [
                    "attention.self.query",
                    "attention.self.key",
                    "attention.self.value",
                    "attention.output.dense",
                    "attention.output.LayerNorm",
                ],
                Architecture::MpNet => [
                    "attention.attn.q",
                    "attention.attn.k",
                    "attention.attn.v",
                    "attention.attn.o",
                    "attention.LayerNorm",
                ],
            };
            let mut dense = |name: &str| -> Result<Dense, EmbedError> {
                let (weight, shape) = f16_matrix(file, &format!("{p}.{name}.weight"))?;
                Dense::new(weight, shape, take(&format!("{p}.{name}.bias"))?)
            };
            let q = dense(q)?;
            let k = dense(k)?;
            let v = dense(v)?;
            let output = dense(o)?;
            let intermediate = dense("intermediate.dense")?;
            let feed_forward = dense("output.dense")?;
            let mut norm = |name: &str| -> Result<Norm, EmbedError> {
                Ok(Norm {
                    weight: take(&format!("{p}.{name}.weight"))?,
                    bias: take(&format!("{p}.{name}.bias"))?,
                    eps,
                })
            };
            layers.push(Layer {
                qkv: Dense::stack(&[q, k, v])?,
                output,
                attention_norm: norm(attention_norm)?,
                intermediate,
                feed_forward,
                output_norm: norm("output.LayerNorm")?,
            });
        }
        let embedding_norm = Norm {
            weight: take("embeddings.LayerNorm.weight")?,
            bias: take("embeddings.LayerNorm.bias")?,
            eps,
        };
        let mut positions = take("embeddings.position_embeddings.weight")?;
        if positions.dims() != [config.max_position_embeddings, config.hidden_size] {
            return Err(EmbedError::Load(format!(
                "position embeddings of shape {:?}",
                positions.dims()
            )));
        }
        let heads = config.num_attention_heads;
        let (first_position, relative_bias) = match architecture {
            Architecture::Bert => {
                let types = take("embeddings.token_type_embeddings.weight")?;
                positions = positions.broadcast_add(&types.get(0)?)?;
                (0, None)
            }
            Architecture::MpNet => {
                let relative = take("encoder.relative_attention_bias.weight")?;
                if relative.dims() != [config.relative_attention_num_buckets, heads] {
                    return Err(EmbedError::Load(format!(
                        "a relative bias of shape {:?}",
                        relative.dims()
                    )));
                }
                (
                    config.pad_token_id as usize + 1,
                    Some(relative.flatten_all()?.to_vec1::<f32>()?),
                )
            }
        };
        Ok(Encoder {
            config,
            positions,
            first_position,
            embedding_norm,
            relative_bias,
            layers,
        })
    }

    /// The longest text the position table takes, in tokens.
    pub fn max_tokens(&self) -> usize {
        self.config.max_position_embeddings - self.first_position
    }

    /// Token vectors of the last layer, `(n, len, hidden)`, for the word vectors
    /// `(n, len, hidden)` of `n` texts of `len` tokens each (no padding).
    pub fn forward(
        &self,
        words: Tensor,
        n: usize,
        len: usize,
        device: &Device,
    ) -> Result<Tensor, EmbedError> {
        let c = &self.config;
        if len > self.max_tokens() {
            return Err(EmbedError::Tokenize(format!(
                "a text of {len} tokens is longer than the model's {}",
                self.max_tokens()
            )));
        }
        let positions = self.positions.narrow(0, self.first_position, len)?;
        let mut hidden = self
            .embedding_norm
            .forward(&words.broadcast_add(&positions)?)?;
        let heads = c.num_attention_heads;
        let head_dim = c.hidden_size / heads;
        let bias = match &self.relative_bias {
            Some(relative) => Some(self.position_bias(relative, len, device)?),
            None => None,
        };
        let scale = 1.0 / (head_dim as f64).sqrt();
        for layer in &self.layers {
            let qkv = layer
                .qkv
                .forward(&hidden)?
                .reshape((n, len, 3, heads, head_dim))?
                .permute((2, 0, 3, 1, 4))?;
            let q = qkv.get(0)?.contiguous()?;
            let k = qkv.get(1)?.contiguous()?;
            let v = qkv.get(2)?.contiguous()?;
            let mut scores = (q.matmul(&k.t()?)? * scale)?;
            if let Some(bias) = &bias {
                scores = scores.broadcast_add(bias)?;
            }
            let probs = candle_nn::ops::softmax_last_dim(&scores)?;
            let context = probs
                .matmul(&v)?
                .transpose(1, 2)?
                .reshape((n, len, c.hidden_size))?;
            let attended = layer
                .attention_norm
                .forward(&(layer.output.forward(&context)? + &hidden)?)?;
            let inner = layer.intermediate.forward(&attended)?.gelu_erf()?;
            hidden = layer
                .output_norm
                .forward(&(layer.feed_forward.forward(&inner)? + attended)?)?;
        }
        Ok(hidden)
    }

    /// The relative-position bias of every (query, key) pair, `(1, heads, len, len)`.
    fn position_bias(
        &self,
        relative: &[f32],
        len: usize,
        device: &Device,
    ) -> candle_core::Result<Tensor> {
        let heads = self.config.num_attention_heads;
        let buckets = self.config.relative_attention_num_buckets;
        let mut values = vec![0f32; heads * len * len];
        for i in 0..len {
            for j in 0..len {
                let b = relative_bucket(i as i64 - j as i64, buckets);
                for h in 0..heads {
                    values[(h * len + i) * len + j] = relative[b * heads + h];
                }
            }
        }
        Tensor::from_vec(values, (1, heads, len, len), device)
    }

    /// Floating-point operations of one pass over a text of `tokens` tokens: the dense
    /// layers' products and the attention's two, 2 per multiply-add.
    pub fn pass_flops(&self, tokens: usize) -> f64 {
        let t = tokens as f64;
        let per_layer: f64 = self.layers.first().map_or(0.0, |l| {
            [&l.qkv, &l.output, &l.intermediate, &l.feed_forward]
                .iter()
                .map(|d| d.multiply_adds() as f64)
                .sum()
        });
        let attention = 2.0 * t * t * self.config.hidden_size as f64;
        2.0 * self.layers.len() as f64 * (t * per_layer + attention)
    }

    /// Width of the token vectors.
    pub fn hidden_size(&self) -> usize {
        self.config.hidden_size
    }

    /// Rows in the word table.
    pub fn vocab_size(&self) -> usize {
        self.config.vocab_size
    }
}

/// A 2-D f16 tensor of the weights file, in place when its bytes are aligned for f16
/// (they are in safetensors files, whose data offsets are even), else copied.
fn f16_matrix(
    file: &safetensors::SafeTensors<'static>,
    name: &str,
) -> Result<(Cow<'static, [f16]>, [usize; 2]), EmbedError> {
    let view = file
        .tensor(name)
        .map_err(|_| EmbedError::Load(format!("the weights lack {name}")))?;
    let shape = match (view.dtype(), view.shape()) {
        (safetensors::Dtype::F16, &[rows, cols]) => [rows, cols],
        (t, s) => {
            return Err(EmbedError::Load(format!(
                "{name} is {t:?} {s:?}, expected a f16 matrix"
            )))
        }
    };
    let bytes: &'static [u8] = view.data();
    let values = match bytemuck::try_cast_slice::<u8, f16>(bytes) {
        Ok(values) => Cow::Borrowed(values),
        Err(_) => Cow::Owned(
            bytes
                .chunks_exact(2)
                .map(|b| f16::from_le_bytes([b[0], b[1]]))
                .collect(),
        ),
    };
    Ok((values, shape))
}

/// MPNet's bucket of a relative distance `query − key` (`relative_position_bucket`):
/// half the buckets for each direction, exact up to a quarter of them, then
/// logarithmic up to [`MAX_DISTANCE`]. Computed in f32 as the reference does.
fn relative_bucket(query_minus_key: i64, buckets: usize) -> usize {
    let half = buckets / 2;
    let mut bucket = if query_minus_key < 0 { half } else { 0 };
    let n = query_minus_key.unsigned_abs() as usize;
    let exact = half / 2;
    if n < exact {
        bucket += n;
    } else {
        let scaled = ((n as f32 / exact as f32).ln() / (MAX_DISTANCE as f32 / exact as f32).ln()
            * (half - exact) as f32) as usize;
        bucket += (exact + scaled).min(half - 1);
    }
    bucket
}

/// Last-layer token vectors `(n, len, hidden)` mean-pooled and L2-normalised, as
/// sentence-transformers does for both models (no padding to leave out).
pub(crate) fn mean_pool(hidden: &Tensor) -> candle_core::Result<Tensor> {
    let mean = hidden.mean(1)?;
    let norm = mean
        .sqr()?
        .sum_keepdim(D::Minus1)?
        .sqrt()?
        .clamp(1e-12, f32::MAX)?;
    mean.broadcast_div(&norm)
}

#[cfg(test)]
mod tests {
    use super::relative_bucket;

    #[test]
    fn buckets_follow_the_reference() {
        // What transformers 4's `MPNetEncoder.relative_position_bucket` returns for
        // these query − key distances (run in Python, its argument key − query).
        let cases = [
            (0, 0),
            (1, 1),
            (7, 7),
            (8, 8),
            (12, 9),  // ln(1.5)/ln(16)·8 = 1.17
            (16, 10), // ln 2 / ln 16 · 8 = 2
            (127, 15),
            (500, 15),
            (-1, 17),
            (-8, 24),
            (-16, 26),
            (-200, 31),
        ];
        for (d, want) in cases {
            assert_eq!(relative_bucket(d, 32), want, "distance {d}");
        }
    }
}
