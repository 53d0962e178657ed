"""``predef export``: argument parsing for :mod:`agents.learning.export`."""

from __future__ import annotations

import argparse

from agents.cli._base import add_policy, command


def _add_export(p: argparse.ArgumentParser) -> None:
    add_policy(p, default=None)
    p.add_argument("--format", default="onnx", choices=("onnx", "torchscript"),
                   help="onnx (onnxruntime and every ONNX runtime) or torchscript (torch.jit.load)")
    p.add_argument("--out", required=True, metavar="FILE", help="the file to write")
    p.add_argument("--overwrite", action="store_true", help="replace --out if it exists")
    p.add_argument("--check-steps", type=int, default=1000,
                   help="closed-loop observations the file is checked on against the policy")


@command("export", "write a learned policy as an ONNX or TorchScript file that runs without "
                   "this project")(_add_export)
def _run_export(args: argparse.Namespace) -> int:
    from agents.learning.export import export_policy

    r = export_policy(args.policy, args.out, args.format, env_id=args.env_id,
                      check_steps=args.check_steps, overwrite=args.overwrite)
    inputs = ", ".join(r["inputs"])
    note = ("; u_base is the base controller's action (it keeps state and runs outside the "
            "file)" if r["residual"] else "")
    print(f"wrote {r['out']} ({r['format']}; inputs {inputs} -> action{note}); max |difference| "
          f"from the policy on {r['check_steps']} closed-loop observations: "
          f"{r['max_abs_difference']:.3g}")
    return 0
