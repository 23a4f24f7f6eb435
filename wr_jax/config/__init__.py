"""What a run is asked to do: the config schema and its dotted keys, the sweep's design grid.

``schema`` validates a YAML file into a frozen ``Config`` and holds the dotted-key tools
(``get``, ``with_overrides``, axes); ``grid`` turns its sweep into a ``Design``;
``reference`` writes docs/config.md from the schema.  The schema's public names are
re-exported here: ``wr_jax.config.load``, ``wr_jax.config.Config``.
"""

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
    get,
    is_sweepable,
    key_values,
    load,
    load_with,
    read_yaml,
    resolve_axis,
    set_values,
    with_overrides,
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
    "with_overrides",
]
