"""The same names as `consor bench --names`, one at a time, with sentence-transformers
(PyTorch, 2 threads), for the ratio that command prints. Run by it, never in CI:

    python3 scripts/bench_torch_names.py MODEL_DIR < names.json

MODEL_DIR holds config.json, tokenizer.json and the f16 weights consor loads
(model.f16.safetensors); they are linked into a temporary sentence-transformers folder
and widened to f32 by PyTorch, so the model, the pooling (mean, normalised) and the
names are consor's. Prints one JSON object: p50_ms, p99_ms, versions.
"""
import json
import pathlib
import sys
import tempfile
import time

import warnings

warnings.simplefilter("ignore")
import torch
import sentence_transformers
from sentence_transformers import SentenceTransformer, models

torch.set_num_threads(2)
source = pathlib.Path(sys.argv[1]).resolve()
names = json.load(sys.stdin)
with tempfile.TemporaryDirectory() as tmp:
    folder = pathlib.Path(tmp)
    for name in ("config.json", "tokenizer.json"):
        (folder / name).symlink_to(source / name)
    (folder / "model.safetensors").symlink_to(source / "model.f16.safetensors")
    encoder = models.Transformer(str(folder), model_kwargs={"torch_dtype": torch.float32})
    width = getattr(encoder, "get_embedding_dimension", encoder.get_word_embedding_dimension)()
    pooling = models.Pooling(width, "mean")
    model = SentenceTransformer(modules=[encoder, pooling, models.Normalize()], device="cpu")
    model.encode(["warm up"], normalize_embeddings=True)
    times = []
    for name in names:
        start = time.perf_counter()
        model.encode([name], normalize_embeddings=True)
        times.append((time.perf_counter() - start) * 1e3)
times.sort()
pick = lambda p: times[round((len(times) - 1) * p)]
print(json.dumps({
    "p50_ms": pick(0.5),
    "p99_ms": pick(0.99),
    "torch": torch.__version__,
    "sentence_transformers": sentence_transformers.__version__,
    "threads": torch.get_num_threads(),
}))
