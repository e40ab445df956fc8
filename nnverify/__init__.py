"""nnverify: verify and bound nearest-neighbor control of multi-agent systems.

Importing the package does nothing beyond defining names: no solver options are set, nothing
is printed, heavy modules (cvxpy, scipy.spatial, matplotlib) load only when used.
"""


__version__ = "0.1.0"

from .actionset import ActionSet as ActionSet
from .actionset import action_set as action_set
from .actionset import load_action_set as load_action_set
from .errors import InvalidInput as InvalidInput
from .errors import NNVerifyError as NNVerifyError
from .errors import NotCertified as NotCertified
from .errors import SolverFailure as SolverFailure

__all__ = sorted(
    [
        "ActionSet",
        "InvalidInput",
        "NNVerifyError",
        "NotCertified",
        "SolverFailure",
        "__version__",
        "action_set",
        "load_action_set",
    ]
)
