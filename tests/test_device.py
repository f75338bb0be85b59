"""Device discipline without a GPU: on the smoke path (train with MPC collection, evaluate with
the planner), every tensor ``ria_core`` makes is made on the config's device, and no tensor
goes to numpy without passing through ``.cpu()`` first.

On a CPU every tensor is on the CPU, so a tensor made off the config's device, or a ``.numpy()``
of a device tensor, works here and fails only on a GPU. :class:`DeviceDiscipline` makes those
mistakes visible on the CPU: a ``TorchFunctionMode`` that sees every torch call and records each
place in ``ria_core`` that

* calls a tensor factory (``torch.zeros``, ``torch.as_tensor``, ``torch.randn``, ...) without a
  ``device=``, so its tensor lands on the default device whatever the config says; or
* calls ``.numpy()`` (or ``np.asarray``) on a tensor that did not come from ``.cpu()``, which
  fails on a GPU tensor.

Module state is exempt: a parameter or buffer made in a module's constructor
(``nn.Parameter(torch.empty(...))``, ``register_buffer(..., torch.zeros(...))``) is drawn on the
CPU and moved with the module by ``.to(device)``, so that one seed gives the same initial
network on every device. The test then checks that the model's parameters and buffers are on
the config's device.
"""

from __future__ import annotations

import json
import linecache
import sys
import weakref
from pathlib import Path

import pytest
import torch
from torch.overrides import TorchFunctionMode

import ria_core
from ria_core.experiment.run_folder import load_run
from ria_core.experiment.runs import analyse_run, evaluate_run, run
from ria_core.experiment.training import use_tf32
from ria_core.method.config import Config

LIBRARY_PARENT = Path(ria_core.__file__).parent.parent
LIBRARY = str(Path(ria_core.__file__).parent) + "/"
TORCH = str(Path(torch.__file__).parent) + "/"

FACTORIES = {
    torch.zeros,
    torch.ones,
    torch.empty,
    torch.full,
    torch.rand,
    torch.randn,
    torch.randint,
    torch.randperm,
    torch.arange,
    torch.linspace,
    torch.logspace,
    torch.eye,
    torch.tensor,
    torch.as_tensor,
    torch.normal,
    torch.empty_strided,
    torch.scalar_tensor,
}
"""Functions that make a tensor from sizes or Python data, on the default device unless told."""
TO_NUMPY = {torch.Tensor.numpy, torch.Tensor.__array__}
MODULE_STATE = ("nn.Parameter(", "register_buffer(")
"""Source of a line whose factory call makes module state (moved by ``.to(device)``)."""


def _library_site(skip_torch: bool) -> str | None:
    """``file:line`` of the ``ria_core`` code that made the torch call being handled, or None
    when code outside ``ria_core`` made it.

    A tensor factory is implemented in C, so its caller is the frame right outside the mode; a
    factory called by torch itself (``nn.Linear`` making its weight) is torch's, not ours.
    ``Tensor.__array__`` is Python inside torch, so for it (``skip_torch``) torch's frames are
    passed over to find who asked numpy for an array."""
    frame = sys._getframe(2)  # past __torch_function__ and this function
    while frame is not None:
        path = frame.f_code.co_filename
        if path == __file__ or (skip_torch and path.startswith(TORCH)):
            frame = frame.f_back
            continue
        if not path.startswith(LIBRARY):
            return None
        return f"{Path(path).relative_to(LIBRARY_PARENT)}:{frame.f_lineno}"
    return None


class DeviceDiscipline(TorchFunctionMode):
    """Records, in :attr:`offences` (``{"file:line": what}``), each place in ``ria_core`` that
    makes a tensor without ``device=`` or calls ``.numpy()`` on a tensor not from ``.cpu()``."""

    def __init__(self) -> None:
        super().__init__()
        self.offences: dict[str, str] = {}
        self._host: set[int] = set()  # ids of live tensors that came from .cpu()

    def _mark_host(self, tensor: torch.Tensor) -> None:
        self._host.add(id(tensor))
        weakref.finalize(tensor, self._host.discard, id(tensor))

    def __torch_function__(self, func, types, args=(), kwargs=None):
        kwargs = kwargs or {}
        if func in FACTORIES and kwargs.get("device") is None:
            # as_tensor of a tensor keeps that tensor's device: not an offence.
            keeps = func is torch.as_tensor and isinstance(args[0], torch.Tensor)
            site = None if keeps else _library_site(skip_torch=False)
            if site is not None and not any(mark in _source(site) for mark in MODULE_STATE):
                self.offences.setdefault(site, f"torch.{func.__name__} without device=")
        elif func in TO_NUMPY and id(args[0]) not in self._host:
            site = _library_site(skip_torch=True)
            if site is not None:
                self.offences.setdefault(site, ".numpy() of a tensor not moved with .cpu()")
        result = func(*args, **kwargs)
        first = args[0] if args else None
        if func is torch.Tensor.cpu:
            # On a CPU, .cpu() returns the tensor itself: mark a view of it, so that the tensor
            # does not count as moved wherever else it is used.
            result = result.view_as(result) if result is first else result
            self._mark_host(result)
        elif isinstance(first, torch.Tensor) and id(first) in self._host:
            # What is computed from a host tensor (indexing, .detach(), .float()) is on the host.
            for out in result if isinstance(result, tuple | list) else (result,):
                if isinstance(out, torch.Tensor):
                    self._mark_host(out)
        return result


def _source(site: str) -> str:
    path, line = site.rsplit(":", 1)
    return linecache.getline(str(LIBRARY_PARENT / path), int(line))


def _report(offences: dict[str, str]) -> str:
    return "\n".join(f"{site}: {what}: {_source(site).strip()}" for site, what in offences.items())


# ---------------------------------------------------------------------- the detector itself
def _in_library(code: str) -> dict[str, str]:
    """The offences of ``code`` run as if it were a line of ``ria_core`` (a file name there)."""
    discipline = DeviceDiscipline()
    with discipline:
        exec(compile(code, LIBRARY + "_device_probe.py", "exec"), {"torch": torch})
    return discipline.offences


@pytest.mark.parametrize(
    ("code", "what"),
    [
        ("torch.zeros(3)", "torch.zeros without device="),
        ("torch.as_tensor([1.0], device=None)", "torch.as_tensor without device="),
        ("torch.randn(2, 3, generator=torch.Generator())", "torch.randn without device="),
        ("torch.ones(2, device='cpu').numpy()", ".numpy() of a tensor not moved with .cpu()"),
        ("x = torch.ones(2, device='cpu'); x.cpu(); x.numpy()", ".numpy() of a tensor not"),
    ],
)
def test_the_detector_names_each_offence(code, what):
    offences = _in_library(code)
    assert list(offences) == ["ria_core/_device_probe.py:1"]
    assert offences["ria_core/_device_probe.py:1"].startswith(what)


@pytest.mark.parametrize(
    "code",
    [
        "torch.zeros(3, device='cpu')",
        "torch.ones(2, device='cpu').cpu().numpy()",
        "torch.ones(2, 2, device='cpu').detach().cpu()[0].float().numpy()",
        "import numpy; numpy.asarray(torch.ones(2, device='cpu').cpu())",
    ],
)
def test_the_detector_lets_device_tensors_and_host_copies_pass(code):
    assert _in_library(code) == {}


def test_the_detector_ignores_code_outside_the_library():
    discipline = DeviceDiscipline()
    with discipline:
        torch.zeros(3).numpy()
    assert discipline.offences == {}


# ---------------------------------------------------------------------- the smoke path
TINY = {
    "iterations": 2,  # iteration 1 collects with the MPC planner (the smoke preset's "mpc")
    "epochs_per_iteration": 1,
    "max_steps_per_epoch": 2,
    "tmcl_warmup_iterations": 1,
    "eval_settings": 1,  # zero-shot returns: the planner again, in a test setting
    "eval_transitions": 50,
}


DEVICES = ["cpu", *(["cuda"] if torch.cuda.is_available() else [])]
"""The devices the smoke path runs on here: the CPU always, a GPU where there is one."""


def _tf32(device: str) -> bool:
    """Whether ``metrics.json`` must say TF32 was on: a CUDA card of compute capability 8+."""
    return device == "cuda" and torch.cuda.get_device_capability()[0] >= 8


@pytest.mark.parametrize("device", DEVICES)
@pytest.mark.parametrize("method", ["ria", "tmcl", "cadm"])
def test_training_evaluation_and_planning_make_tensors_on_the_config_device(
    method, device, tmp_path
):
    config = Config.for_scale("smoke", method=method, seed=0, device=device, **TINY)
    assert config.collect == "mpc" and config.eval_returns
    discipline = DeviceDiscipline()
    with discipline:
        metrics = run(config, tmp_path / "run", progress=False)
    assert discipline.offences == {}, "\n" + _report(discipline.offences)
    assert metrics["test_return"]["episodes"] == 1
    stored = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert (stored["method"], stored["matmul_tf32"]) == (method, _tf32(device))


@pytest.mark.parametrize("device", DEVICES)
def test_a_reloaded_run_evaluates_and_analyses_on_the_config_device(device, tmp_path):
    """``ria evaluate`` and ``ria analyse`` of a saved run: reload, evaluate, cluster."""
    config = Config.for_scale("smoke", method="ria", seed=0, device=device, **TINY)
    run(config, tmp_path / "run", progress=False)
    discipline = DeviceDiscipline()
    with discipline:
        result = load_run(tmp_path / "run")
        metrics = evaluate_run(result, progress=False)
        report = analyse_run(result)
    assert discipline.offences == {}, "\n" + _report(discipline.offences)
    assert metrics["prediction_error"]["test"] > 0
    assert 0 <= report["clustering"]["both"]["v_measure"] <= 1
    on = {t.device.type for t in [*result.model.parameters(), *result.model.buffers()]}
    assert on == {device}


def test_load_run_puts_the_model_on_the_device_asked_for(tmp_path, monkeypatch):
    config = Config.for_scale("smoke", method="cadm", seed=0, device="cpu", **TINY)
    run(config, tmp_path / "run", progress=False)
    moved = []
    monkeypatch.setattr(torch.nn.Module, "to", lambda self, *a, **k: moved.append(a) or self)
    load_run(tmp_path / "run", device="cpu")
    assert moved == [(torch.device("cpu"),)]
    with pytest.raises(ValueError, match="no CUDA GPU"):
        if torch.cuda.is_available():
            pytest.skip("this machine has a GPU")
        load_run(tmp_path / "run", device="cuda")


# ---------------------------------------------------------------------- TF32
@pytest.fixture
def tf32_switches():
    """torch's process-wide TF32 switches, put back after the test."""
    saved = torch.backends.cuda.matmul.allow_tf32, torch.backends.cudnn.allow_tf32
    torch.backends.cuda.matmul.allow_tf32 = torch.backends.cudnn.allow_tf32 = False
    yield
    torch.backends.cuda.matmul.allow_tf32, torch.backends.cudnn.allow_tf32 = saved


@pytest.mark.parametrize(
    ("capability", "expected"), [((8, 0), True), ((9, 0), True), ((7, 5), False)]
)
def test_tf32_is_turned_on_for_a_cuda_card_that_has_it(
    tf32_switches, monkeypatch, capability, expected
):
    # No GPU here: the card's compute capability is what use_tf32 asks torch about.
    monkeypatch.setattr(torch.cuda, "get_device_capability", lambda device=None: capability)
    assert use_tf32(torch.device("cuda")) is expected
    assert torch.backends.cuda.matmul.allow_tf32 is expected
    assert torch.backends.cudnn.allow_tf32 is expected


def test_tf32_is_left_alone_on_a_cpu(tf32_switches):
    assert use_tf32(torch.device("cpu")) is False
    assert not torch.backends.cuda.matmul.allow_tf32
