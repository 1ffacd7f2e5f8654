"""The basis of the unknown moment: one table of the functions F whose weights beta the controller adapts.

The adaptive law models the part of the plant's moment the known terms (Table 2) miss as

    M_unknown(theta, theta_dot) ~ beta . F(theta, theta_dot),   F_i = function_i(theta, theta_dot, psi, U)

(the paper's "Control and Adaptation Laws": "the choice of these functions is the designer's prerogative").
:data:`BASIS_FUNCTIONS` is the only place the functions are written; everything else (the controller's
parameter lengths, the estimates message's ``basis_names``, the /wdm/estimates_array labels, CSV columns,
the batch runner, compare, the compiled robustness kernel) takes the length and the names from it, through
the controller parameter ``basis`` (a list of names from this table; default :data:`PAPER_BASIS`).

Each function takes theta (rad), theta_dot (rad/s), psi (rad, the known terms' c.g. angle) and U (m/s, the
known terms' freestream speed) and returns F_i in ``unit``; the weight beta_i is in N*m per that unit
(:attr:`BasisFunction.beta_unit`).  The functions use only ``math`` on floats, so the robustness kernel
compiles them with numba as they stand (wdm_core/vec_kernel.py).

Adding a basis function: write it here, add its row to :data:`BASIS_FUNCTIONS`, name it in the ``basis``
parameter of a controller params file.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable, Sequence

from wdm_core.errors import ConfigError

#: Signature of a basis function: (theta rad, theta_dot rad/s, psi rad, u_inf m/s) -> F_i.
BasisFn = Callable[[float, float, float, float], float]


def gravity(theta: float, theta_dot: float, psi: float, u_inf: float) -> float:
    """cos(theta + psi) (dimensionless): the gravity moment's shape (psi close to the true gamma)."""
    return math.cos(theta + psi)


def stiffness(theta: float, theta_dot: float, psi: float, u_inf: float) -> float:
    """-theta cos(theta) (rad): low-order stiffness; also absorbs the error of psi against gamma."""
    return -theta * math.cos(theta)


def damping(theta: float, theta_dot: float, psi: float, u_inf: float) -> float:
    """-(theta_dot / U) cos(theta) (rad/m): damping."""
    return -(theta_dot / u_inf) * math.cos(theta)


def stiffness_nl(theta: float, theta_dot: float, psi: float, u_inf: float) -> float:
    """theta |theta| cos(theta) (rad^2): higher-order stiffness (highly nonlinear aerodynamics, post-stall)."""
    return theta * abs(theta) * math.cos(theta)


def damping_nl(theta: float, theta_dot: float, psi: float, u_inf: float) -> float:
    """-(theta_dot / U) |theta_dot / U| cos(theta) (rad^2/m^2): quadratic damping (beyond the paper)."""
    r = theta_dot / u_inf
    return -r * abs(r) * math.cos(theta)


@dataclass(frozen=True)
class BasisFunction:
    """One row of the table: ``name`` (snake_case; the estimate's label is ``beta_<name>``), the function,
    the unit of F_i, a description, and ``pe_bound`` (N*m per unit of F_i): the default half-width of the
    prediction-error law's projection box for beta_i (parameters pe_beta_min / pe_beta_max)."""

    name: str
    function: BasisFn
    unit: str
    description: str
    pe_bound: float

    @property
    def beta_unit(self) -> str:
        """Unit of the weight beta_i (N*m per unit of F_i)."""
        return 'N*m' if self.unit == '1' else f'N*m/({self.unit})'


#: The table: every basis function the controller can use, by name.
BASIS_FUNCTIONS: dict[str, BasisFunction] = {b.name: b for b in (
    BasisFunction('gravity', gravity, '1', "the paper's beta_0 cos(theta + psi): gravitational moments", 10.0),
    BasisFunction('stiffness', stiffness, 'rad', "the paper's beta_1 term -theta cos(theta): low-order stiffness",
                  30.0),
    BasisFunction('damping', damping, 'rad/m', "the paper's beta_2 term -(theta_dot/U) cos(theta): damping", 30.0),
    BasisFunction('stiffness_nl', stiffness_nl, 'rad^2',
                  "the paper's beta_3 term theta |theta| cos(theta): higher-order stiffness", 60.0),
    BasisFunction('damping_nl', damping_nl, 'rad^2/m^2',
                  '-(theta_dot/U) |theta_dot/U| cos(theta): quadratic damping (not in the paper)', 300.0),
)}

#: The paper's four functions, in its order (beta_0..beta_3): the default of the parameter ``basis``, and the
#: basis of every recording made before the estimates carried their basis names.
PAPER_BASIS: tuple[str, ...] = ('gravity', 'stiffness', 'damping', 'stiffness_nl')


def check_basis(names: Any, param: str = 'basis') -> tuple[str, ...]:
    """The names as a tuple, or ConfigError(param) naming the problem: a non-empty list of distinct names
    from :data:`BASIS_FUNCTIONS`."""
    if isinstance(names, str) or not isinstance(names, (list, tuple)) or not names:
        raise ConfigError(param, f'must be a non-empty list of basis function names from {sorted(BASIS_FUNCTIONS)}, '
                          f'got {names!r}')
    out = tuple(str(n) for n in names)
    unknown = [n for n in out if n not in BASIS_FUNCTIONS]
    if unknown:
        raise ConfigError(param, f'unknown basis function {unknown[0]!r}; known: {sorted(BASIS_FUNCTIONS)} '
                          '(wdm_core/basis.py)')
    if len(set(out)) != len(out):
        raise ConfigError(param, f'lists a basis function twice: {list(out)}')
    return out


def functions(names: Sequence[str]) -> tuple[BasisFn, ...]:
    """The functions of the named basis, in order."""
    return tuple(BASIS_FUNCTIONS[n].function for n in check_basis(names))


def label(name: str) -> str:
    """The estimate of basis function ``name`` as CSV columns, array labels and plots name it: ``beta_<name>``."""
    return 'beta_' + name


def labels(names: Sequence[str]) -> tuple[str, ...]:
    """:func:`label` of each name, in order."""
    return tuple(label(n) for n in names)


def evaluate(fns: Sequence[BasisFn], theta: float, theta_dot: float, psi: float, u_inf: float) -> tuple[float, ...]:
    """F for the state theta (rad), theta_dot (rad/s) with the known psi (rad) and U (m/s)."""
    return tuple(f(theta, theta_dot, psi, u_inf) for f in fns)


def names_of_recording(basis_names: Sequence[str], n_beta: int) -> tuple[str, ...]:
    """The basis of a recorded estimate: its ``basis_names`` field, or (a recording from before the field,
    float64[4] beta) the paper's four; ValueError if the names do not match the number of values."""
    names = tuple(basis_names) if len(basis_names) else (PAPER_BASIS if n_beta == len(PAPER_BASIS) else ())
    if len(names) != n_beta:
        raise ValueError(f'the estimates hold {n_beta} beta values but name {len(names)} basis functions '
                         f'({list(names)})')
    return names
