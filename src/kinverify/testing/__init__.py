"""The contract of a mechanism, checked: :func:`check_mechanism` (as scikit-learn's
``check_estimator`` checks an estimator).

Any object that implements the :class:`~kinverify.mechanism.Mechanism` protocol, built in or
from another package, can be run through every check the analyses rely on::

    >>> import kinverify
    >>> from kinverify.testing import check_mechanism
    >>> outcome = check_mechanism(kinverify.load_mechanism(None))
    >>> outcome["jacobian_params"], outcome["device_file_round_trip"]
    ('passed', 'passed')

:func:`check_mechanism` runs them all and raises :class:`MechanismContractError` (an
``AssertionError``) at the first failure, naming the check, the posture and the numbers.
:func:`mechanism_checks` yields each check as ``(name, callable)`` so that a test suite can
report them one by one (``pytest.mark.parametrize("name", CHECK_NAMES)``, then
``dict(mechanism_checks(mech))[name]()``). A check that does not apply (no ``inverse``, no
``with_parameters``, a kind with no device-file writer) raises :class:`CheckSkipped`, a
``unittest.SkipTest``, which pytest reports as skipped.

Postures are drawn in the box :func:`posture_box` (inside ``input_bounds``) with a
``numpy.random.Generator`` (seeded by default, so every run draws the same), and only those
``forward`` calls valid are used (:func:`sample_postures`). Every check runs with Python's
warnings turned into errors (a mechanism never warns; numpy's floating-point state is its
default, ``under`` ignored) and any exception a mechanism's method raises is a failure.
What each check asserts, and its tolerance: ``docs/conventions.md``, "Checking a mechanism".

The package imports numpy and kinverify only (no pytest, no hypothesis): a mechanism's own
test suite can use it with any test runner.
"""

from __future__ import annotations

import functools
import math
import warnings
from collections.abc import Callable, Iterator

import numpy as np

from ..errors import InvalidInputError
from ..mechanism import Mechanism
from ._base import BreachError, CheckSkipped, Context, MechanismContractError
from ._kinematic_checks import (
    check_describe,
    check_inverse_round_trip,
    check_jacobian_inputs,
    check_jacobian_params,
    check_masking,
    check_parameter_broadcasting,
    check_protocol_attributes,
    check_shapes,
)
from ._value_checks import (
    check_copies,
    check_device_file_round_trip,
    check_immutability,
    check_with_parameters,
)
from .postures import DEFAULT_SEED, posture_box, sample_postures

__all__ = ["CHECK_NAMES", "DEFAULT_POSTURES", "DEFAULT_SEED", "CheckSkipped",
           "MechanismContractError", "check_mechanism", "mechanism_checks", "posture_box",
           "sample_postures"]

#: Postures each check uses by default.
DEFAULT_POSTURES = 32

_CHECKS: dict[str, Callable[[Context], None]] = {
    "protocol_attributes": check_protocol_attributes,
    "describe": check_describe,
    "shapes": check_shapes,
    "jacobian_inputs": check_jacobian_inputs,
    "jacobian_params": check_jacobian_params,
    "inverse_round_trip": check_inverse_round_trip,
    "parameter_broadcasting": check_parameter_broadcasting,
    "masking": check_masking,
    "copies": check_copies,
    "immutability": check_immutability,
    "with_parameters": check_with_parameters,
    "device_file_round_trip": check_device_file_round_trip,
}

#: The names of the checks, in the order they run.
CHECK_NAMES: tuple[str, ...] = tuple(_CHECKS)


# ------------------------------------------------------------------ running them
def _run(name: str, check: Callable[[Context], None], ctx: Context) -> None:
    """Run one check with warnings as errors; any failure as a MechanismContractError."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with np.errstate(divide="warn", over="warn", invalid="warn", under="ignore"):
            try:
                check(ctx)
            except CheckSkipped:
                raise
            except BreachError as e:
                raise MechanismContractError(f"{name}: {e}", check=name,
                                             posture=e.posture) from e.__cause__
            except Exception as e:
                raise MechanismContractError(f"{name}: {type(e).__name__}: {e}",
                                             check=name) from e


def _settings(rng: object, n_postures: int, rtol: float, atol: float,
              jacobian_rtol: float) -> None:
    if rng is not None and not isinstance(rng, np.random.Generator):
        raise InvalidInputError(f"rng must be a numpy.random.Generator (or None: seeded with "
                                f"{DEFAULT_SEED}), got {rng!r}", name="rng")
    if isinstance(n_postures, bool) or not isinstance(n_postures, int) or n_postures < 6:
        raise InvalidInputError(f"n_postures must be a whole number >= 6, got {n_postures!r}",
                                name="n_postures")
    for what, value in (("rtol", rtol), ("atol", atol), ("jacobian_rtol", jacobian_rtol)):
        if isinstance(value, bool) or not isinstance(value, int | float) or \
                not (math.isfinite(value) and value >= 0):
            raise InvalidInputError(f"{what} must be a finite number >= 0, got {value!r}",
                                    name=what)


def mechanism_checks(mech: Mechanism, *, rng: np.random.Generator | None = None,
                     n_postures: int = DEFAULT_POSTURES, rtol: float = 1e-9,
                     atol: float = 1e-9, jacobian_rtol: float = 1e-5
                     ) -> Iterator[tuple[str, Callable[[], None]]]:
    """Each check of the contract as ``(name, check)``: ``check()`` returns None when the
    mechanism passes, raises :class:`MechanismContractError` when it fails and
    :class:`CheckSkipped` when the check does not apply. Every name of :data:`CHECK_NAMES`
    is given, in that order; the checks share the postures drawn (once, when first needed).

    Parameters: as :func:`check_mechanism`.

    Examples
    --------
    In a test suite (one test per check, reported by name)::

        @pytest.mark.parametrize("name", CHECK_NAMES)
        def test_my_mechanism(name):
            dict(mechanism_checks(MyMechanism()))[name]()
    """
    _settings(rng, n_postures, rtol, atol, jacobian_rtol)
    ctx = Context(mech, np.random.default_rng(DEFAULT_SEED) if rng is None else rng,
                  n_postures, float(rtol), float(atol), float(jacobian_rtol))
    return iter([(name, functools.partial(_run, name, check, ctx))
                 for name, check in _CHECKS.items()])


def check_mechanism(mech: Mechanism, *, rng: np.random.Generator | None = None,
                    n_postures: int = DEFAULT_POSTURES, rtol: float = 1e-9,
                    atol: float = 1e-9, jacobian_rtol: float = 1e-5) -> dict[str, str]:
    """Check that ``mech`` keeps the contract every analysis relies on; raise at the first
    failure.

    Parameters
    ----------
    mech : Mechanism
        Any object implementing the protocol (a :class:`~kinverify.mechanism.PlanarMechanism`
        or not).
    rng : numpy.random.Generator, optional
        Draws the postures and the moved parameter vectors; by default one seeded with
        :data:`DEFAULT_SEED` (every run draws the same).
    n_postures : int
        Valid postures drawn (at least 6).
    rtol, atol : float
        What "agree" means wherever a value is computed two ways (a round trip through the
        inverse, a batch against one call at a time, ``with_parameters`` against
        ``params=``, a device file read back): ``|a - b| <= atol + rtol |b|``, in the value's
        own unit (mm, the inputs', the parameters'). Copies (pickle, deepcopy) must give the
        same bits.
    jacobian_rtol : float
        How closely each analytic Jacobian column agrees with central differences, relative
        to the column's largest magnitude over the postures (a rounding floor and an estimate
        of the difference's truncation error are added: ``docs/conventions.md``).

    Returns
    -------
    dict
        Each check's name: ``"passed"`` or ``"skipped: <why>"``.

    Raises
    ------
    MechanismContractError
        The first check that fails (an ``AssertionError``), naming the check, the posture
        and the numbers.
    InvalidInputError
        A setting out of range.

    Examples
    --------
    >>> import kinverify
    >>> from kinverify.testing import check_mechanism
    >>> five_bar = kinverify.FiveBar(a1=(0, 0), a2=(100, 0), proximal=(120, 120),
    ...                              distal=(150, 150))
    >>> sorted(set(check_mechanism(five_bar).values()))
    ['passed']
    """
    outcome: dict[str, str] = {}
    for name, check in mechanism_checks(mech, rng=rng, n_postures=n_postures, rtol=rtol,
                                        atol=atol, jacobian_rtol=jacobian_rtol):
        try:
            check()
        except CheckSkipped as e:
            outcome[name] = f"skipped: {e}"
        else:
            outcome[name] = "passed"
    return outcome
