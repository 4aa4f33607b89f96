"""Checkpoints as data: a run's state in a file that loading cannot turn into code.

A checkpoint is one `.npz` archive (numpy's zip of `.npy` arrays, read with allow_pickle=False):
every numpy array and torch tensor of the state is an array of its own, and the rest (dicts,
lists, numbers, strings) is a JSON skeleton stored as one more array of bytes, in which each
array stands as a tagged reference. Nothing in it is unpickled, so a planted file can hold wrong
numbers but never run code.

The skeleton's tags: {"$array": key}, {"$tensor": key, "dtype": name}, {"$scalar": key} (a numpy
scalar), {"$tuple": [...]}, {"$items": [[key, value], ...]} (a dict whose keys are not all
strings, or one that could be taken for a tag), {"$float": "nan" | "inf" | "-inf"}.
"""

from __future__ import annotations

import io
import json
import math
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

SKELETON = "skeleton"  # the archive's entry that holds the JSON
_TAGS = ("$array", "$tensor", "$scalar", "$tuple", "$items", "$float")


class CheckpointError(ValueError):
    """A checkpoint that cannot be written (a state of other types) or read back."""


def encode(state: Any) -> bytes:
    """The archive's bytes for `state`: nested dicts, lists and tuples of None, bools, ints,
    floats, strings, numpy arrays and scalars, and torch tensors."""
    arrays: dict[str, np.ndarray] = {}
    skeleton = _encode(state, arrays, "state")
    arrays[SKELETON] = np.frombuffer(json.dumps(skeleton).encode(), dtype=np.uint8)
    out = io.BytesIO()
    np.savez(out, **arrays)
    return out.getvalue()


def decode(path: Path) -> Any:
    """The state a checkpoint file holds; CheckpointError if it is no checkpoint of this form."""
    try:
        with np.load(path, allow_pickle=False) as archive:
            arrays = {name: archive[name] for name in archive.files}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as error:
        raise CheckpointError(f"not a checkpoint archive ({_short(error)})") from None
    if SKELETON not in arrays or arrays[SKELETON].dtype != np.uint8:
        raise CheckpointError("the archive has no skeleton")
    try:
        skeleton = json.loads(arrays.pop(SKELETON).tobytes().decode("utf-8"))
        return _decode(skeleton, arrays)
    except (UnicodeDecodeError, ValueError, KeyError, TypeError, RecursionError) as error:
        raise CheckpointError(f"its skeleton is malformed ({_short(error)})") from None


def _encode(value: Any, arrays: dict[str, np.ndarray], path: str) -> Any:
    if isinstance(value, np.generic):  # before float: np.float64 is one
        return {"$scalar": _store(arrays, np.asarray(value))}
    if value is None or isinstance(value, (bool, int, str)):
        return value
    if isinstance(value, float):
        return value if math.isfinite(value) else {"$float": repr(value)}
    if isinstance(value, np.ndarray):
        if value.dtype.hasobject:
            raise CheckpointError(f"{path} is an array of Python objects, which is no data")
        return {"$array": _store(arrays, value)}
    if isinstance(value, (list, tuple)):
        items = [_encode(v, arrays, f"{path}[{i}]") for i, v in enumerate(value)]
        return {"$tuple": items} if isinstance(value, tuple) else items
    if isinstance(value, dict):
        if all(isinstance(k, str) for k in value) and not set(value) & set(_TAGS):
            return {k: _encode(v, arrays, f"{path}.{k}") for k, v in value.items()}
        return {
            "$items": [
                [_encode(k, arrays, f"{path} key"), _encode(v, arrays, f"{path}[{k!r}]")]
                for k, v in value.items()
            ]
        }
    if type(value).__module__.startswith("torch") and hasattr(value, "detach"):
        return _encode_tensor(value, arrays)
    raise CheckpointError(
        f"{path} is a {type(value).__name__}; a checkpoint holds dicts, lists, tuples, numbers, "
        "strings, None, numpy arrays and torch tensors"
    )


def _encode_tensor(tensor: Any, arrays: dict[str, np.ndarray]) -> dict[str, str]:
    import torch  # only states that hold tensors need it, and gcrl_bench.envs never does

    tensor = tensor.detach().cpu()
    dtype = str(tensor.dtype).removeprefix("torch.")
    if tensor.dtype == torch.bfloat16:  # numpy has no bfloat16: keep its bits
        tensor = tensor.view(torch.int16)
    return {"$tensor": _store(arrays, tensor.contiguous().numpy()), "dtype": dtype}


def _store(arrays: dict[str, np.ndarray], array: np.ndarray) -> str:
    key = f"a{len(arrays)}"
    arrays[key] = array
    return key


def _decode(value: Any, arrays: dict[str, np.ndarray]) -> Any:
    if isinstance(value, list):
        return [_decode(v, arrays) for v in value]
    if not isinstance(value, dict):
        return value
    if "$array" in value:
        return arrays[value["$array"]]
    if "$scalar" in value:
        return arrays[value["$scalar"]][()]
    if "$tensor" in value:
        return _decode_tensor(arrays[value["$tensor"]], value["dtype"])
    if "$tuple" in value:
        return tuple(_decode(v, arrays) for v in value["$tuple"])
    if "$items" in value:
        return {_freeze(_decode(k, arrays)): _decode(v, arrays) for k, v in value["$items"]}
    if "$float" in value:
        return float(value["$float"])  # "nan", "inf", "-inf" only: float() reads no code
    return {k: _decode(v, arrays) for k, v in value.items()}


def _decode_tensor(array: np.ndarray, dtype: str) -> Any:
    import torch  # heavy: only tensors need it

    if dtype == "bfloat16":
        return torch.from_numpy(array.copy()).view(torch.bfloat16)
    tensor = torch.from_numpy(array.copy())
    if str(tensor.dtype).removeprefix("torch.") != dtype:
        raise ValueError(f"a tensor of dtype {dtype} is stored as {array.dtype}")
    return tensor


def _freeze(key: Any) -> Any:
    return tuple(_freeze(k) for k in key) if isinstance(key, (list, tuple)) else key


def _short(error: BaseException) -> str:
    text = " ".join(str(error).split()) or type(error).__name__
    return text if len(text) <= 120 else text[:117] + "..."
