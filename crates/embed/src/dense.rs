//! A dense layer `y = x Wᵀ + b` with f16 weights, sized for the encoders' inputs.
//!
//! A name is a handful of tokens, so most products here are thin: a few rows of `x`
//! against a 768 × 3072 weight. A general GEMM (candle's, through the `gemm` crate)
//! packs the whole weight into panels on every call, which for a thin `x` costs more
//! than the arithmetic, and it needs the weight in f32. No crate offers a product with
//! a weight packed once, so thin inputs (at most [`THIN_ROWS`] rows) use the kernel
//! below: blocks of weight rows widened from f16 into a small buffer, then dotted with
//! every row of `x`, the blocks shared out between cores. Wider inputs (a scene's names
//! at once) widen each weight to f32 and use candle's GEMM, which is then the faster.

use crate::EmbedError;
use candle_core::{Device, Tensor};
use half::f16;
use rayon::prelude::*;
use std::borrow::Cow;

/// Inputs with at most this many rows take the thin kernel. Measured on a 3072 × 768
/// weight on the 2-core development machine (medians of 15; thin kernel against
/// widening + candle's GEMM): 32 rows 2.4 against 3.8 ms, 96 rows 12.1 against 20.0,
/// 160 rows 23.4 against 19.7, 256 rows 26.9 against 28.8, 512 rows 58.1 against 38.0.
pub const THIN_ROWS: usize = 128;

/// Weight rows widened and dotted together.
const BLOCK: usize = 4;

/// One dense layer: `weight` is `out × in`, row-major, f16, read in place from the
/// weights file where it can be.
pub(crate) struct Dense {
    weight: Cow<'static, [f16]>,
    bias: Vec<f32>,
    inputs: usize,
    outputs: usize,
}

impl Dense {
    /// A layer from its `outputs × inputs` weight and `outputs` bias (any float dtype).
    pub fn new(
        weight: Cow<'static, [f16]>,
        [outputs, inputs]: [usize; 2],
        bias: Tensor,
    ) -> Result<Dense, EmbedError> {
        if bias.dims() != [outputs] || weight.len() != outputs * inputs {
            return Err(EmbedError::Load(format!(
                "a weight of {} values and a bias of shape {:?} for a {outputs} × {inputs} layer",
                weight.len(),
                bias.dims()
            )));
        }
        Ok(Dense {
            weight,
            bias: bias.to_dtype(candle_core::DType::F32)?.to_vec1()?,
            inputs,
            outputs,
        })
    }

    /// The layers' outputs side by side: one product instead of several.
    pub fn stack(layers: &[Dense]) -> Result<Dense, EmbedError> {
        let inputs = layers.first().map_or(0, |l| l.inputs);
        if layers.iter().any(|l| l.inputs != inputs) {
            return Err(EmbedError::Load("stacked layers differ in width".into()));
        }
        Ok(Dense {
            weight: Cow::Owned(
                layers
                    .iter()
                    .flat_map(|l| l.weight.iter().copied())
                    .collect(),
            ),
            bias: layers.iter().flat_map(|l| l.bias.iter().copied()).collect(),
            inputs,
            outputs: layers.iter().map(|l| l.outputs).sum(),
        })
    }

    /// `x Wᵀ + b` over the last dimension of `x` (f32, any leading shape).
    pub fn forward(&self, x: &Tensor) -> candle_core::Result<Tensor> {
        let dims = x.dims().to_vec();
        let rows = x.elem_count() / self.inputs;
        let mut out_dims = dims.clone();
        if let Some(last) = out_dims.last_mut() {
            *last = self.outputs;
        }
        if rows > THIN_ROWS {
            let weight = Tensor::from_vec(self.widened(), (self.outputs, self.inputs), x.device())?;
            let bias = Tensor::from_slice(&self.bias, self.outputs, x.device())?;
            let y = x
                .reshape((rows, self.inputs))?
                .matmul(&weight.t()?)?
                .broadcast_add(&bias)?;
            return y.reshape(out_dims);
        }
        let input = x.flatten_all()?.to_vec1::<f32>()?;
        let output = self.thin(&input, rows);
        Tensor::from_vec(output, out_dims, &Device::Cpu)
    }

    /// Multiply-adds per input row.
    pub fn multiply_adds(&self) -> usize {
        self.inputs * self.outputs
    }

    /// The weight in f32.
    fn widened(&self) -> Vec<f32> {
        use half::slice::HalfFloatSliceExt;
        let mut out = vec![0f32; self.weight.len()];
        self.weight.convert_to_f32_slice(&mut out);
        out
    }

    /// `rows × outputs` results for `rows × inputs` values.
    fn thin(&self, x: &[f32], rows: usize) -> Vec<f32> {
        let (k, n) = (self.inputs, self.outputs);
        // Each task fills the columns of a run of output blocks: its results
        // transposed (`outputs × rows`) so that tasks write disjoint slices.
        let per_task = (n / BLOCK).div_ceil(rayon::current_num_threads()).max(1) * BLOCK;
        let mut transposed = vec![0f32; n * rows];
        transposed
            .par_chunks_mut(per_task * rows)
            .enumerate()
            .for_each(|(task, out)| {
                let first = task * per_task;
                let count = out.len() / rows;
                let weight = &self.weight[first * k..(first + count) * k];
                kernel(weight, x, k, rows, out);
            });
        let mut y = vec![0f32; rows * n];
        for (o, column) in transposed.chunks_exact(rows).enumerate() {
            let b = self.bias[o];
            for (r, v) in column.iter().enumerate() {
                y[r * n + o] = v + b;
            }
        }
        y
    }
}

/// `out[o * rows + r] = weight[o] · x[r]` for the weight rows given (f16, `k` wide).
fn kernel(weight: &[f16], x: &[f32], k: usize, rows: usize, out: &mut [f32]) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2")
            && std::arch::is_x86_feature_detected!("fma")
            && std::arch::is_x86_feature_detected!("f16c")
        {
            // SAFETY: the CPU has the features the function is compiled for.
            unsafe { kernel_avx2(weight, x, k, rows, out) };
            return;
        }
    }
    kernel_portable(weight, x, k, rows, out);
}

/// The kernel in AVX2 intrinsics (std's `core::arch`; the compiler does not block
/// the registers by itself): per block of four weight rows, widened once with F16C into
/// a buffer that stays in cache, two rows of `x` at a time against all four, eight
/// accumulators of eight lanes.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma,f16c")]
unsafe fn kernel_avx2(weight: &[f16], x: &[f32], k: usize, rows: usize, out: &mut [f32]) {
    use std::arch::x86_64::*;
    const B: usize = 4;
    let count = weight.len() / k;
    if !k.is_multiple_of(8)
        || !count.is_multiple_of(B)
        || x.len() < rows * k
        || out.len() < count * rows
    {
        kernel_portable(weight, x, k, rows, out);
        return;
    }
    unsafe fn hsum(v: __m256) -> f32 {
        let lo = _mm256_castps256_ps128(v);
        let hi = _mm256_extractf128_ps(v, 1);
        let s = _mm_add_ps(lo, hi);
        let s = _mm_add_ps(s, _mm_movehl_ps(s, s));
        let s = _mm_add_ss(s, _mm_shuffle_ps(s, s, 1));
        _mm_cvtss_f32(s)
    }
    let mut wide = vec![0f32; B * k];
    let wp = wide.as_mut_ptr();
    let xp = x.as_ptr();
    let chunks = k / 8;
    for o in (0..count).step_by(B) {
        let src = weight.as_ptr().add(o * k) as *const __m128i;
        for c in 0..B * chunks {
            _mm256_storeu_ps(wp.add(c * 8), _mm256_cvtph_ps(_mm_loadu_si128(src.add(c))));
        }
        let (w0, w1, w2, w3) = (wp, wp.add(k), wp.add(2 * k), wp.add(3 * k));
        let mut r = 0;
        while r + 2 <= rows {
            let (xa, xb) = (xp.add(r * k), xp.add((r + 1) * k));
            let mut acc = [_mm256_setzero_ps(); 8];
            for c in 0..chunks {
                let a = _mm256_loadu_ps(xa.add(c * 8));
                let b = _mm256_loadu_ps(xb.add(c * 8));
                let v0 = _mm256_loadu_ps(w0.add(c * 8));
                let v1 = _mm256_loadu_ps(w1.add(c * 8));
                let v2 = _mm256_loadu_ps(w2.add(c * 8));
                let v3 = _mm256_loadu_ps(w3.add(c * 8));
                acc[0] = _mm256_fmadd_ps(a, v0, acc[0]);
                acc[1] = _mm256_fmadd_ps(a, v1, acc[1]);
                acc[2] = _mm256_fmadd_ps(a, v2, acc[2]);
                acc[3] = _mm256_fmadd_ps(a, v3, acc[3]);
                acc[4] = _mm256_fmadd_ps(b, v0, acc[4]);
                acc[5] = _mm256_fmadd_ps(b, v1, acc[5]);
                acc[6] = _mm256_fmadd_ps(b, v2, acc[6]);
                acc[7] = _mm256_fmadd_ps(b, v3, acc[7]);
            }
            for j in 0..B {
                out[(o + j) * rows + r] = hsum(acc[j]);
                out[(o + j) * rows + r + 1] = hsum(acc[B + j]);
            }
            r += 2;
        }
        if r < rows {
            let xa = xp.add(r * k);
            let mut acc = [_mm256_setzero_ps(); 4];
            for c in 0..chunks {
                let a = _mm256_loadu_ps(xa.add(c * 8));
                acc[0] = _mm256_fmadd_ps(a, _mm256_loadu_ps(w0.add(c * 8)), acc[0]);
                acc[1] = _mm256_fmadd_ps(a, _mm256_loadu_ps(w1.add(c * 8)), acc[1]);
                acc[2] = _mm256_fmadd_ps(a, _mm256_loadu_ps(w2.add(c * 8)), acc[2]);
                acc[3] = _mm256_fmadd_ps(a, _mm256_loadu_ps(w3.add(c * 8)), acc[3]);
            }
            for j in 0..B {
                out[(o + j) * rows + r] = hsum(acc[j]);
            }
        }
    }
}

/// The kernel's loops, written so that the compiler vectorizes them (eight lanes,
/// fused multiply-adds where the target has them): each weight row is widened once
/// into `wide`, then every `x` row is dotted with [`BLOCK`] weight rows at a time.
#[inline(always)]
fn kernel_portable(weight: &[f16], x: &[f32], k: usize, rows: usize, out: &mut [f32]) {
    use half::slice::HalfFloatSliceExt;
    const LANES: usize = 8;
    let mut wide = vec![0f32; BLOCK * k];
    let count = weight.len() / k;
    let mut o = 0;
    while o < count {
        let block = BLOCK.min(count - o);
        weight[o * k..(o + block) * k].convert_to_f32_slice(&mut wide[..block * k]);
        for r in 0..rows {
            let xr = &x[r * k..(r + 1) * k];
            let mut acc = [[0f32; LANES]; BLOCK];
            let chunks = k / LANES;
            for c in 0..chunks {
                let xs: &[f32; LANES] =
                    xr[c * LANES..][..LANES].try_into().unwrap_or(&[0.0; LANES]);
                for (b, a) in acc.iter_mut().enumerate().take(block) {
                    let ws: &[f32; LANES] = wide[b * k + c * LANES..][..LANES]
                        .try_into()
                        .unwrap_or(&[0.0; LANES]);
                    for l in 0..LANES {
                        a[l] = xs[l].mul_add(ws[l], a[l]);
                    }
                }
            }
            for (b, a) in acc.iter().enumerate().take(block) {
                let mut sum: f32 = a.iter().sum();
                for i in chunks * LANES..k {
                    sum = xr[i].mul_add(wide[b * k + i], sum);
                }
                out[(o + b) * rows + r] = sum;
            }
        }
        o += block;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The thin kernel and the GEMM path against a plain triple loop.
    #[test]
    fn both_paths_compute_the_product() {
        // 40 × 48 takes the AVX2 kernel where the CPU has it; 37 × 45 the portable one.
        for (n, k) in [(40, 48), (37, 45)] {
            product_matches(n, k);
        }
    }

    fn product_matches(n: usize, k: usize) {
        let w: Vec<f32> = (0..n * k)
            .map(|i| ((i * 7919) % 113) as f32 / 113.0 - 0.5)
            .collect();
        let b: Vec<f32> = (0..n).map(|i| i as f32 / 10.0).collect();
        let dense = Dense::new(
            Cow::Owned(w.iter().map(|&v| f16::from_f32(v)).collect()),
            [n, k],
            Tensor::from_vec(b.clone(), n, &Device::Cpu).unwrap(),
        )
        .unwrap();
        // The weights as the layer holds them (rounded to f16).
        let w: Vec<f32> = w.iter().map(|&v| f16::from_f32(v).to_f32()).collect();
        for rows in [1, 3, THIN_ROWS, THIN_ROWS + 5] {
            let x: Vec<f32> = (0..rows * k)
                .map(|i| ((i * 104_729) % 97) as f32 / 97.0 - 0.3)
                .collect();
            let t = Tensor::from_vec(x.clone(), (rows, k), &Device::Cpu).unwrap();
            let got = dense.forward(&t).unwrap().to_vec2::<f32>().unwrap();
            for r in 0..rows {
                for o in 0..n {
                    let want: f32 = b[o] + (0..k).map(|i| x[r * k + i] * w[o * k + i]).sum::<f32>();
                    assert!(
                        (got[r][o] - want).abs() < 1e-4,
                        "rows {rows} [{r}][{o}]: {} vs {want}",
                        got[r][o]
                    );
                }
            }
        }
    }
}
