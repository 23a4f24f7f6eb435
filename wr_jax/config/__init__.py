"""What a run is asked to do: the config schema and its dotted keys, the sweep's design grid.

``schema`` validates a YAML file into a frozen ``Config``; ``keys`` reads and overrides its
settings by dotted key and applies a command line's --set and --sweep; ``grid`` turns its
sweep into a ``Design``; ``reference`` writes docs/config.md from the schema.  The public
names of schema and keys are re-exported here: ``wr_jax.config.load``, ``wr_jax.config.get``.
"""

from wr_jax.config.keys import (
    get,
    key_values,
    load_with,
    set_values,
    with_command_line,
    with_overrides,
)
from wr_jax.config.schema import (
    AXIS_ALIASES,
    DESIGN_PARAMETERS,
    GAITS,
    SHIPPED,
    Config,
    ConfigError,
    Range,
    Sampling,
    Water,
    design_key,
    from_dict,
    is_sweepable,
    load,
    read_yaml,
    resolve_axis,
)

__all__ = [
    "AXIS_ALIASES",
    "Config",
    "ConfigError",
    "DESIGN_PARAMETERS",
    "GAITS",
    "Range",
    "SHIPPED",
    "Sampling",
    "Water",
    "design_key",
    "from_dict",
    "get",
    "is_sweepable",
    "key_values",
    "load",
    "load_with",
    "read_yaml",
    "resolve_axis",
    "set_values",
    "with_command_line",
    "with_overrides",
]
