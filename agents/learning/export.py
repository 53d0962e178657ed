"""A learned policy as an ONNX or TorchScript file that runs without this project.

:func:`export_policy` writes the deterministic map of a trained model (a ``predef train`` run,
``best:<task>``, an rl_zoo3 run or an SB3 zip) from the observation its environment emits
(``gym.make(env_id)``: input ``obs``, (n, obs_dim) float32) to the action it takes (output
``action``, (n, 1) float32, the env's units): the saved preprocessing (the RL ids' observation
scale undone, the dropped entries, the VecNormalize statistics), the MLP in float64, and the
map onto the action (clip, ``RescaleAction``, SB3's unscaling of a tanh actor).

A residual agent acts on top of its base controller, which keeps state (the adaptive
estimates eta_hat) and stays outside the file: the file takes its action as a second input
``u_base`` ((n, 1) float64, the env's action units, i.e. a supply fraction on the RL ids)
and returns ``clip(u_base, +-bound) + scale a``. The base controller's settings are in the
file's metadata (``predef.json``: env id, inputs, the base controller's resolved config).

Every export is checked before it is written: the file is run (onnxruntime, torch.jit) on
``check_steps`` closed-loop observations of the Python policy on its environment and must
give its actions to ``tolerance``; the largest difference is returned. Nothing is written
when anything fails (ConfigError naming what is missing).
"""

from __future__ import annotations

import contextlib
import dataclasses
import inspect
import io
import json
import os
import warnings
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from predef_env.config import ConfigError

__all__ = ["FORMATS", "ExportPlan", "export_plan", "export_policy", "load_exported",
           "closed_loop_observations"]

FORMATS = ("onnx", "torchscript")
EXTRA = 'pip install "predef-env[export]"'
_OPSET, _IR_VERSION = 17, 9  # what onnxruntime 1.1x and later run


@dataclasses.dataclass
class ExportPlan:
    """The deterministic map of a policy as arithmetic (float64 unless a cast says so).

    ``ops`` act in turn on the observation (n, obs_dim): ``("cast", "float32"|"float64")``,
    ``("mul"|"sub"|"div", array)``, ``("gather", indices)`` (columns), ``("clip", low,
    high)``, ``("linear", W^T, b)``, ``("tanh",)``, ``("relu",)``, ``("concat_base", u_per_action,
    u_max, base_obs_scale)`` (append the base action as a feature, residual only) and
    ``("residual", action_scale, base_bound)`` (``clip(u_base, +-bound) + scale a``).
    """

    obs_dim: int
    ops: list[tuple[Any, ...]]
    residual: bool
    metadata: dict[str, Any]


def _vecnormalize_ops(vn: Any) -> list[tuple[Any, ...]]:
    if vn is None or not vn.norm_obs:
        return []
    rms = vn.obs_rms
    return [("cast", "float64"), ("sub", np.asarray(rms.mean, dtype=np.float64)),
            ("div", np.sqrt(np.asarray(rms.var, dtype=np.float64) + vn.epsilon)),
            ("clip", -float(vn.clip_obs), float(vn.clip_obs))]


def _mlp_ops(actor: Any) -> list[tuple[Any, ...]]:
    layers = getattr(actor, "layers", None)
    if layers is None:
        raise ConfigError("its network is not an MLP of Linear / Tanh / ReLU layers")
    return [("linear", w, b) if kind == "linear" else (kind,) for kind, w, b in layers]


def _rescale_ops(u_limit: float) -> list[tuple[Any, ...]]:
    """a -> action of :func:`agents.learning.residual.rescale_map` (Gymnasium's
    ``rescale_box`` in float32, then the clip to +-u_limit)."""
    from gymnasium import spaces
    from gymnasium.wrappers.utils import rescale_box

    box = spaces.Box(-u_limit, u_limit, (1,), np.float32)
    _, _, backward = rescale_box(box, np.float32(-1.0), np.float32(1.0))
    closure = inspect.getclosurevars(backward).nonlocals
    if not {"gradient", "intercept"} <= set(closure):
        raise ConfigError("the installed gymnasium's rescale_box is not the affine map "
                          "this export writes")
    return [("cast", "float32"), ("sub", np.asarray(closure["intercept"])),
            ("div", np.asarray(closure["gradient"])), ("clip", box.low, box.high)]


def _action_wrapper_ops(wrapper: Any) -> list[tuple[Any, ...]]:
    """An rl_zoo3 action wrapper as ops: Gymnasium's ``RescaleAction`` ((a - intercept) /
    gradient, its ``rescale_box`` map) and ``ClipAction``; ConfigError for any other."""
    from gymnasium.wrappers import ClipAction, RescaleAction

    if isinstance(wrapper, RescaleAction):
        closure = inspect.getclosurevars(wrapper.func).nonlocals
        if {"gradient", "intercept"} <= set(closure):
            return [("sub", np.asarray(closure["intercept"], dtype=np.float64)),
                    ("div", np.asarray(closure["gradient"], dtype=np.float64))]
    elif isinstance(wrapper, ClipAction):
        space = wrapper.env.action_space
        return [("clip", space.low, space.high)]
    raise ConfigError(f"its rl_zoo3 env_wrapper {type(wrapper).__name__} changes the action "
                      "outside the network (RescaleAction and ClipAction can be exported)")


def export_plan(policy: Any, name: str = "policy") -> ExportPlan:
    """The :class:`ExportPlan` of a loaded learned policy (:func:`agents.policy.load_policy`).

    Raises:
        ConfigError: a policy this cannot write (an analytic controller, a network other
            than an MLP, rl_zoo3 env wrappers), naming why.
    """
    from agents.control.task_adapter import RawObservationPolicy  # noqa: PLC0415
    from agents.learning.loader import LearnedPolicy  # noqa: PLC0415
    from agents.learning.zoo import SB3Policy  # noqa: PLC0415

    def refuse(why: str) -> ConfigError:
        return ConfigError(f"policy {name!r} cannot be exported: {why}")

    ops: list[tuple[Any, ...]] = []
    inner = policy
    if isinstance(policy, RawObservationPolicy):
        ops.append(("cast", "float64"))
        ops.append(("mul", np.asarray(policy.obs_scale, dtype=np.float64)))
        inner = policy.policy
    meta: dict[str, Any] = {"env_id": getattr(policy, "env_id", None),
                            "env_kwargs": getattr(policy, "env_kwargs", {})}
    if isinstance(inner, LearnedPolicy):
        if inner._actor is None:
            raise refuse(f"its network ({inner.resolved.get('backend')}) has no numpy actor")
        ops.append(("cast", "float32"))
        obs_dim = inner.obs_dim
        if inner.residual and inner.include_base:
            ops.append(("concat_base", inner.u_per_action, inner.u_max, inner.base_obs_scale))
        ops.append(("gather", inner.keep))
        ops += _vecnormalize_ops(inner.vecnormalize)
        ops.append(("cast", "float32"))
        ops.append(("cast", "float64"))
        try:
            ops += _mlp_ops(inner._actor)
        except ConfigError as exc:
            raise refuse(str(exc)) from None
        ops.append(("clip", -1.0, 1.0))
        if inner.residual:
            ops.append(("residual", inner.action_scale, inner.base_bound))
            ops.append(("cast", "float32"))
            meta["base_controller"] = inner.resolved.get("controller_resolved")
        else:
            ops += _rescale_ops(inner.u_limit)
        meta["algo"] = inner.resolved.get("algo")
        residual = inner.residual
    elif isinstance(inner, SB3Policy):
        if inner.obs_wrappers:
            raise refuse("its rl_zoo3 env_wrapper changes the observation outside the "
                         "network (evaluate it with predef evaluate instead)")
        try:
            wrapper_ops = [op for w in inner.action_wrappers for op in _action_wrapper_ops(w)]
        except ConfigError as exc:
            raise refuse(str(exc)) from None
        if inner.actor is None:
            raise refuse("its network is not an MLP of Linear / Tanh / ReLU layers")
        obs_dim = int(np.prod(inner.observation_space.shape))
        ops.append(("cast", "float32"))
        ops += _vecnormalize_ops(inner.vecnormalize)
        ops += [("cast", "float32"), ("cast", "float64")]
        ops += _mlp_ops(inner.actor)
        box = inner.action_space
        if inner.squash:  # SB3's unscale_action: low + 0.5 (a + 1) (high - low)
            width = np.asarray(box.high - box.low, dtype=np.float64)  # float32 difference
            ops += [("add", np.ones_like(width)), ("mul", 0.5 * width),
                    ("add", np.asarray(box.low, dtype=np.float64))]
        else:
            ops.append(("clip", box.low, box.high))
        ops += wrapper_ops
        ops.append(("cast", "float32"))
        meta["algo"] = inner.algo
        residual = False
    else:
        kind = type(getattr(inner, "controller", inner)).__name__
        raise refuse(f"it is an analytic controller ({kind}), not a trained model: export "
                     "takes a predef train run, best:<task>, an rl_zoo3 run or an SB3 zip")
    meta["inputs"] = {"obs": f"(n, {obs_dim}) float32: the observation the env emits"}
    if residual:
        meta["inputs"]["u_base"] = ("(n, 1) float64: the base controller's action on the same "
                                    "observation, in the env's action units (it keeps state and "
                                    "runs outside this file; its settings: base_controller)")
    meta["outputs"] = {"action": "(n, 1) float32: the env's action"}
    return ExportPlan(obs_dim, ops, residual, meta)


# ----------------------------------------------------------------------------- writers


def _onnx_bytes(plan: ExportPlan) -> bytes:
    try:
        import onnx
        from onnx import TensorProto, helper, numpy_helper
    except ImportError as exc:
        raise ConfigError(f"--format onnx needs the onnx package: {EXTRA} ({exc})") from None

    nodes, inits = [], []
    count = [0]

    def name(stem: str) -> str:
        count[0] += 1
        return f"{stem}_{count[0]}"

    def const(value: Any, dtype: Any) -> str:
        n = name("c")
        inits.append(numpy_helper.from_array(np.asarray(value, dtype=dtype), n))
        return n

    def node(op: str, inputs: list[str], **attrs: Any) -> str:
        out = name(op.lower())
        nodes.append(helper.make_node(op, inputs, [out], **attrs))
        return out

    dtype = np.float32  # the dtype the current value has
    x = "obs"
    for op in plan.ops:
        kind = op[0]
        if kind == "cast":
            dtype = np.float32 if op[1] == "float32" else np.float64
            x = node("Cast", [x], to=TensorProto.FLOAT if dtype is np.float32 else TensorProto.DOUBLE)
        elif kind in ("mul", "sub", "div", "add"):
            x = node(kind.capitalize(), [x, const(op[1], dtype)])
        elif kind == "gather":
            x = node("Gather", [x, const(op[1], np.int64)], axis=1)
        elif kind == "clip":
            x = node("Min", [node("Max", [x, const(op[1], dtype)]), const(op[2], dtype)])
        elif kind == "linear":
            x = node("MatMul", [x, const(op[1], np.float64)])
            if op[2] is not None:
                x = node("Add", [x, const(op[2], np.float64)])
        elif kind in ("tanh", "relu"):
            x = node(kind.capitalize(), [x])
        elif kind == "concat_base":  # clip(u_base u_per_action, +-u_max) / scale, as float32
            _, per, u_max, scale = op
            extra = node("Mul", ["u_base", const(per, np.float64)])
            extra = node("Min", [node("Max", [extra, const(-u_max, np.float64)]),
                                 const(u_max, np.float64)])
            extra = node("Cast", [node("Div", [extra, const(scale, np.float64)])],
                         to=TensorProto.FLOAT)
            x = node("Concat", [x, extra], axis=1)
        elif kind == "residual":
            _, scale, bound = op
            base = "u_base"
            if bound is not None:
                base = node("Min", [node("Max", [base, const(-bound, np.float64)]),
                                    const(bound, np.float64)])
            x = node("Add", [base, node("Mul", [x, const(scale, np.float64)])])
    nodes.append(helper.make_node("Identity", [x], ["action"]))
    inputs = [helper.make_tensor_value_info("obs", TensorProto.FLOAT, ["n", plan.obs_dim])]
    if plan.residual:
        inputs.append(helper.make_tensor_value_info("u_base", TensorProto.DOUBLE, ["n", 1]))
    graph = helper.make_graph(nodes, "predef_policy", inputs,
                              [helper.make_tensor_value_info("action", TensorProto.FLOAT, ["n", 1])],
                              initializer=inits)
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", _OPSET)],
                              producer_name="predef-env")
    model.ir_version = _IR_VERSION
    helper.set_model_props(model, {"predef.json": json.dumps(plan.metadata, default=_jsonable)})
    onnx.checker.check_model(model)
    return model.SerializeToString()


def _torchscript_bytes(plan: ExportPlan) -> bytes:
    import torch

    consts: list[Any] = []

    def t(value: Any, dtype: Any) -> torch.Tensor:
        tensor = torch.as_tensor(np.asarray(value, dtype=dtype))
        consts.append(tensor)
        return tensor

    steps = []
    dtype = np.float32
    for op in plan.ops:  # the constants, converted once, in the dtype they meet
        kind = op[0]
        if kind == "cast":
            dtype = np.float32 if op[1] == "float32" else np.float64
            steps.append((kind, torch.float32 if dtype is np.float32 else torch.float64))
        elif kind in ("mul", "sub", "div", "add"):
            steps.append((kind, t(op[1], dtype)))
        elif kind == "gather":
            steps.append((kind, t(op[1], np.int64)))
        elif kind == "clip":
            steps.append((kind, t(op[1], dtype), t(op[2], dtype)))
        elif kind == "linear":
            steps.append((kind, t(op[1], np.float64), None if op[2] is None else t(op[2], np.float64)))
        elif kind in ("concat_base", "residual"):
            steps.append((kind, *op[1:]))
        else:
            steps.append((kind,))

    class Exported(torch.nn.Module):
        def forward(self, obs: torch.Tensor, u_base: torch.Tensor | None = None) -> torch.Tensor:
            x = obs
            for step in steps:
                kind = step[0]
                if kind == "cast":
                    x = x.to(step[1])
                elif kind == "mul":
                    x = x * step[1]
                elif kind == "sub":
                    x = x - step[1]
                elif kind == "div":
                    x = x / step[1]
                elif kind == "add":
                    x = x + step[1]
                elif kind == "gather":
                    x = x.index_select(1, step[1])
                elif kind == "clip":
                    x = torch.minimum(torch.maximum(x, step[1]), step[2])
                elif kind == "linear":
                    x = x @ step[1] if step[2] is None else x @ step[1] + step[2]
                elif kind == "tanh":
                    x = torch.tanh(x)
                elif kind == "relu":
                    x = torch.relu(x)
                elif kind == "concat_base":
                    _, per, u_max, scale = step
                    extra = torch.clamp(u_base * per, -u_max, u_max) / scale
                    x = torch.cat([x, extra.to(torch.float32)], dim=1)
                elif kind == "residual":
                    _, scale, bound = step
                    base = u_base if bound is None else torch.clamp(u_base, -bound, bound)
                    x = base + x * scale
            return x

    example = (torch.zeros(2, plan.obs_dim, dtype=torch.float32),)
    if plan.residual:
        example += (torch.zeros(2, 1, dtype=torch.float64),)
    buf = io.BytesIO()
    # straight-line arithmetic: tracing records it for any batch size; torch 2.9+ marks
    # torch.jit deprecated (in favour of torch.export), the format users asked for stays
    with torch.no_grad(), _quiet_jit():
        traced = torch.jit.trace(Exported().eval(), example, check_trace=False)
        torch.jit.save(traced, buf, _extra_files={"predef.json": json.dumps(plan.metadata,
                                                                            default=_jsonable)})
    return buf.getvalue()


@contextlib.contextmanager
def _quiet_jit() -> Iterator[None]:
    """No torch.jit DeprecationWarnings (one per call otherwise) inside."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", category=DeprecationWarning, message=r"`torch\.jit")
        yield


def _jsonable(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    return str(value)


# ----------------------------------------------------------------------------- readers


def load_exported(source: str | os.PathLike | bytes, fmt: str | None = None):
    """An exported file as a function ``(obs, u_base=None) -> action`` (numpy in and out), run
    by onnxruntime (``.onnx``) or ``torch.jit`` (``.pt``/``torchscript``); the inference the
    file's users run, without this project.

    Args:
        source: the file's path, or its bytes (then ``fmt`` says which format).
        fmt: ``"onnx"`` or ``"torchscript"`` (None: from the path's suffix).

    Returns:
        The function ``(obs, u_base=None) -> action``.

    Raises:
        ConfigError: the runtime the format needs is not installed.
    """
    if fmt is None:
        fmt = "onnx" if str(source).endswith(".onnx") else "torchscript"
    if fmt == "onnx":
        try:
            import onnxruntime as ort
        except ImportError as exc:
            raise ConfigError(f"running an ONNX file needs onnxruntime: {EXTRA} ({exc})") from None
        options = ort.SessionOptions()
        options.intra_op_num_threads = 1
        session = ort.InferenceSession(source if isinstance(source, bytes) else os.fspath(source),
                                       options, providers=["CPUExecutionProvider"])
        names = [i.name for i in session.get_inputs()]

        def run_onnx(obs: np.ndarray, u_base: np.ndarray | None = None) -> np.ndarray:
            feed = {"obs": np.asarray(obs, dtype=np.float32).reshape(-1, session.get_inputs()[0].shape[1])}
            if "u_base" in names:
                feed["u_base"] = np.asarray(u_base, dtype=np.float64).reshape(-1, 1)
            return session.run(["action"], feed)[0]

        return run_onnx
    import torch

    with _quiet_jit():
        module = torch.jit.load(io.BytesIO(source) if isinstance(source, bytes)
                                else os.fspath(source))

    def run_torch(obs: np.ndarray, u_base: np.ndarray | None = None) -> np.ndarray:
        args = [torch.as_tensor(np.asarray(obs, dtype=np.float32))]
        if u_base is not None:
            args.append(torch.as_tensor(np.asarray(u_base, dtype=np.float64).reshape(-1, 1)))
        with torch.no_grad():
            return module(*args).numpy()

    return run_torch


# ----------------------------------------------------------------------------- the job


def closed_loop_observations(policy: Any, env: Any, steps: int = 1000, seed: int = 0
                             ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """``steps`` observations the policy meets driving ``env`` (episodes seeded ``seed``,
    ``seed + 1``, ...), its actions on them and, for a residual agent, its base controller's
    actions (``last_u_base``; None otherwise)."""
    obs_rows, act_rows, base_rows = [], [], []
    episode = 0
    obs, _ = env.reset(seed=seed)
    policy.reset(seed)
    for _ in range(steps):
        action, _ = policy.predict(obs)
        obs_rows.append(np.asarray(obs, dtype=np.float32))
        act_rows.append(np.asarray(action, dtype=np.float32).reshape(-1))
        base = getattr(policy, "last_u_base", None)
        if base is not None:
            base_rows.append(np.asarray(base, dtype=np.float64).reshape(-1))
        obs, _, term, trunc, _ = env.step(action)
        if term or trunc:
            episode += 1
            obs, _ = env.reset(seed=seed + episode)
            policy.reset(seed + episode)
    return (np.stack(obs_rows), np.stack(act_rows),
            np.stack(base_rows) if base_rows else None)


def export_policy(spec: str, out: str | os.PathLike, fmt: str = "onnx", *,
                  env_id: str | None = None, check_steps: int = 1000, tolerance: float = 1e-5,
                  overwrite: bool = False) -> dict[str, Any]:
    """Write the learned policy ``spec`` as an ONNX or TorchScript file (module docstring).

    Args:
        spec: a policy spec of :func:`agents.policy.load_policy` naming a trained model.
        out: the file to write (its folder is created).
        fmt: ``onnx`` or ``torchscript``.
        env_id: the registered id a bare SB3 zip was trained on (``--env``).
        check_steps: closed-loop observations the file is checked on (>= 1).
        tolerance: the largest |difference| from the Python policy's actions allowed.
        overwrite: replace an existing ``out``.

    Returns:
        ``{"out", "format", "inputs", "outputs", "env_id", "residual", "check_steps",
        "max_abs_difference"}``.

    Raises:
        ConfigError: an unknown format, an existing ``out``, a policy that cannot be
            exported, a missing package, a check that fails; nothing is written then.
    """
    from agents.policy import load_policy, policy_label, policy_run_config  # noqa: PLC0415
    from agents.run_config import make_env  # noqa: PLC0415

    if fmt not in FORMATS:
        raise ConfigError(f"format must be one of {list(FORMATS)}, got {fmt!r}")
    if check_steps < 1:
        raise ConfigError(f"check_steps must be >= 1, got {check_steps}")
    out = Path(out)
    if out.exists() and not overwrite:
        raise ConfigError(f"--out {out} exists (pass --overwrite to replace it)")
    if out.is_dir():
        raise ConfigError(f"--out {out} is a folder, not a file")
    found = policy_run_config(spec, env_id)
    if found is None:
        raise ConfigError(f"policy {spec!r} cannot be exported: it is not a trained model "
                          "(export takes a predef train run, best:<task>, an rl_zoo3 run or an "
                          "SB3 zip with --env)")
    env = make_env(found[0])
    policy = load_policy(spec, found[0], env)
    plan = export_plan(policy, policy_label(spec))
    data = _onnx_bytes(plan) if fmt == "onnx" else _torchscript_bytes(plan)
    obs, actions, u_base = closed_loop_observations(policy, make_env(found[0]), check_steps)
    exported = load_exported(data, fmt)(obs, u_base)
    diff = float(np.max(np.abs(np.asarray(exported, dtype=np.float64) - actions)))
    if not diff <= tolerance:
        raise ConfigError(f"the exported {fmt} file differs from the policy by {diff:.3g} "
                          f"(> {tolerance:g}) on {check_steps} closed-loop observations; "
                          "nothing written")
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.name}.tmp")
    tmp.write_bytes(data)
    os.replace(tmp, out)
    return {"out": str(out), "format": fmt, "inputs": plan.metadata["inputs"],
            "outputs": plan.metadata["outputs"], "env_id": plan.metadata["env_id"],
            "residual": plan.residual, "check_steps": check_steps, "max_abs_difference": diff}
