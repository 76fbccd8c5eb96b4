"""A plug-in's own setting checked at its bounds as ``plugins.own_values`` checks it (tests of the tool path, the
part program and the MuJoCo plant): each bound accepted as given, a step past each refused with the rule's words."""
import pytest

from pm5dof_graph import plugins
from pm5dof_graph.params import ConfigError

POSITIVE = 1e-9  # a lowest accepted value of 1e-9 stands for a setting that must be > 0


def assert_bounds(cls, what: str, given: dict, name: str, low, high, below, above) -> None:
    """``name`` of ``cls`` (its other required values in ``given``) accepted at ``low`` and ``high``, refused at
    ``below`` and ``above`` (None: no maximum) with exactly ``what: name: must be ...``."""
    for value in (low, high):
        assert plugins.own_values(cls, {**given, name: value}, what)[name] == value
    refusals = [(below, f"must be > 0, got {below}" if low == POSITIVE else f"must be >= {low}, got {below}")]
    refusals += [] if above is None else [(above, f"must be <= {high}, got {above}")]
    for value, rule in refusals:
        with pytest.raises(ConfigError) as error:
            plugins.own_values(cls, {**given, name: value}, what)
        assert str(error.value) == f"{what}: {name}: {rule}", name
