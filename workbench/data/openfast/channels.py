"""Which OpenFAST file channels feed which target of a workbench record.

The targets are the 16 states and 2 inputs of method.md section 1 and the auxiliary channels
of :mod:`workbench.data.schema`. :data:`DEFAULT_ALIASES` lists the file channels tried for each
target; a :class:`ChannelMap` replaces them per target with the user's names.
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from workbench.data import schema
from workbench.errors import ConfigError, DataError, close_matches

#: Default file channels tried for each target, in order (matching ignores case and the
#: ``_[unit]`` suffix). Synonyms are those of OpenFAST's output lists (ElastoDyn: ``TTDspFA`` =
#: ``YawBrTDxt``, ``RotSpeed`` = ``LSSTipVxa`` = ``LSSTipVxs`` = ``LSSTipV``, ``RotThrust`` =
#: ``LSShftFxa``) and of FAST v7 (``WaveElev``, ``WindVxi``). ``RtVAvgxh`` is the last resort
#: for the hub wind: it is the rotor-averaged wind relative to the moving rotor, not the free
#: wind at a fixed point, and using it is recorded. Derivative targets with no default channel
#: (``TTDspFA_dot``, ``RotSpeed_dot``) come from the differentiator.
DEFAULT_ALIASES: Mapping[str, tuple[str, ...]] = {
    "PtfmSurge": ("PtfmSurge",),
    "PtfmSway": ("PtfmSway",),
    "PtfmHeave": ("PtfmHeave",),
    "PtfmRoll": ("PtfmRoll",),
    "PtfmPitch": ("PtfmPitch",),
    "PtfmYaw": ("PtfmYaw",),
    "TTDspFA": ("TTDspFA", "YawBrTDxt"),
    "RotSpeed": ("RotSpeed", "LSSTipVxa", "LSSTipVxs", "LSSTipV"),
    "PtfmSurge_dot": ("PtfmTVxi",),
    "PtfmSway_dot": ("PtfmTVyi",),
    "PtfmHeave_dot": ("PtfmTVzi",),
    "PtfmRoll_dot": ("PtfmRVxi",),
    "PtfmPitch_dot": ("PtfmRVyi",),
    "PtfmYaw_dot": ("PtfmRVzi",),
    "TTDspFA_dot": (),
    "RotSpeed_dot": (),
    "Wave1Elev": ("Wave1Elev", "WaveElev"),
    "Wind1VelX": ("Wind1VelX", "WindVxi", "RtVAvgxh"),
    "BldPitch1": ("BldPitch1",),
    "GenTq": ("GenTq",),
    "RotThrust": ("RotThrust", "LSShftFxa"),
    "GenPwr": ("GenPwr",),
    "RtVAvgxh": ("RtVAvgxh",),
}

#: Every target of a record, in record order: states, inputs, auxiliary channels.
TARGETS: tuple[str, ...] = schema.STATES + schema.INPUTS + tuple(schema.AUXILIARY)
#: Targets a file must have (displacements and inputs); the rest are derived or optional.
REQUIRED: frozenset[str] = frozenset(schema.DISPLACEMENTS + schema.INPUTS)
#: The derivative targets, one per displacement.
DERIVATIVES: tuple[str, ...] = tuple(f"{n}_dot" for n in schema.DISPLACEMENTS)
#: The platform's rotation angles and their rate targets (z-y'-x'' Euler angles).
ROTATIONS: tuple[str, str, str] = ("PtfmRoll", "PtfmPitch", "PtfmYaw")
ROTATION_RATES: tuple[str, str, str] = ("PtfmRoll_dot", "PtfmPitch_dot", "PtfmYaw_dot")
#: Lower-case name of the rotor-averaged relative wind, the hub wind's last resort.
ROTOR_RELATIVE_WIND = "rtvavgxh"

_SUFFIX = re.compile(r"^(?P<name>.*?)[_ ]?(?:\[(?P<b>[^\[\]]*)\]|\((?P<p>[^()]*)\))\s*$")


def split_channel(column: str) -> tuple[str, str]:
    """Split a column name like ``PtfmSurge_[m]`` or ``PtfmRoll_(deg)`` into name and unit.

    Parameters
    ----------
    column : str
        A column name of ``FASTOutputFile.toDataFrame()`` or a bare channel name.

    Returns
    -------
    (str, str)
        The channel name and its unit (``""`` when the column has no unit suffix).
    """
    m = _SUFFIX.match(column.strip())
    if not m or not m.group("name"):
        return column.strip(), ""
    unit = m.group("b") if m.group("b") is not None else m.group("p")
    return m.group("name").strip(), unit.strip()


def _base_name(name: str) -> str:
    return split_channel(name)[0]


@dataclass(frozen=True)
class ChannelMap:
    """Which file channels feed each target of the record, in order of preference.

    Parameters
    ----------
    entries : tuple of (str, tuple of str)
        ``(target, (file channel, ...))`` pairs for every target of :data:`DEFAULT_ALIASES`.
        Build instances with :meth:`from_overrides` rather than directly.
    overridden : frozenset of str
        Targets whose candidates were given by the user: a missing channel is then an error
        even for a derivative or auxiliary target.

    Notes
    -----
    Matching is case-insensitive on the channel name without its ``_[unit]`` suffix; the first
    candidate present in the file wins. A user entry replaces the default candidates of its
    target. An empty list for a derivative or auxiliary target means "do not take it from the
    file" (a derivative then comes from the differentiator).
    """

    entries: tuple[tuple[str, tuple[str, ...]], ...] = field(
        default_factory=lambda: tuple(DEFAULT_ALIASES.items())
    )
    overridden: frozenset[str] = frozenset()

    def __post_init__(self) -> None:
        known = {t for t, _ in self.entries}
        missing = [t for t in TARGETS if t not in known]
        if missing:
            raise ConfigError(f"a ChannelMap needs candidates for every target; missing {missing}.")

    @classmethod
    def from_overrides(
        cls, overrides: Mapping[str, str | Sequence[str]] | ChannelMap | None = None
    ) -> ChannelMap:
        """Default aliases with the user's entries replacing those of their targets.

        Parameters
        ----------
        overrides : mapping of str to str or sequence of str, ChannelMap, or None
            ``target -> file channel name`` or ``target -> [names, ...]`` (tried in order).
            A ``ChannelMap`` is returned unchanged; ``None`` or ``{}`` gives the defaults.

        Returns
        -------
        ChannelMap

        Raises
        ------
        ConfigError
            For an unknown target, a name that is not a non-empty string, or an empty list for
            a required (displacement or input) target.
        """
        if isinstance(overrides, ChannelMap):
            return overrides
        return cls().with_overrides(overrides or {})

    def with_overrides(self, overrides: Mapping[str, str | Sequence[str]]) -> ChannelMap:
        """Return a copy with ``overrides`` replacing the candidates of their targets.

        Parameters
        ----------
        overrides : mapping of str to str or sequence of str
            As in :meth:`from_overrides`.

        Returns
        -------
        ChannelMap

        Raises
        ------
        ConfigError
            As in :meth:`from_overrides`.
        """
        if not isinstance(overrides, Mapping):
            raise ConfigError(
                f"channel_map must be a mapping of target -> file channel, got "
                f"{type(overrides).__name__}."
            )
        aliases = dict(self.entries)
        done = set(self.overridden)
        for target, value in overrides.items():
            if target not in aliases:
                raise ConfigError(
                    f"channel_map has the unknown target {target!r}"
                    f"{close_matches(str(target), TARGETS)}; expected one of the 16 states, "
                    f"the 2 inputs or the auxiliary channels {', '.join(schema.AUXILIARY)}."
                )
            names = (value,) if isinstance(value, str) else value
            if not isinstance(names, Sequence) or not all(
                isinstance(n, str) and n.strip() for n in names
            ):
                raise ConfigError(
                    f"channel_map[{target!r}] is {value!r}; expected a file channel name or a "
                    "list of names."
                )
            if not names and target in REQUIRED:
                raise ConfigError(
                    f"channel_map[{target!r}] is empty; a displacement or input channel needs at "
                    "least one file channel name."
                )
            aliases[target] = tuple(_base_name(n.strip()) for n in names)
            if names:
                done.add(target)
            else:
                done.discard(target)
        return ChannelMap(tuple(aliases.items()), frozenset(done))

    @property
    def aliases(self) -> dict[str, tuple[str, ...]]:
        """Candidates per target as a plain dict."""
        return dict(self.entries)

    def candidates(self, target: str) -> tuple[str, ...]:
        """File channel names tried for ``target``, in order.

        Parameters
        ----------
        target : str
            A state, input or auxiliary channel name.

        Returns
        -------
        tuple of str
        """
        return self.aliases[target]


def require_channels(
    p: Path, cmap: ChannelMap, index: Mapping[str, int], file_names: Sequence[str]
) -> None:
    """Raise one DataError naming every required channel the file lacks (another turbine's set).

    Parameters
    ----------
    p : Path
        The file (for the message).
    cmap : ChannelMap
        Candidates per target; required are the displacements, the inputs and every target
        the user named.
    index : mapping of str to int
        Lower-case file channel name -> column.
    file_names : sequence of str
        The file's channel names (for close matches in the message).

    Raises
    ------
    DataError
        When a required target has none of its candidates in the file.
    """
    missing = []
    for target in TARGETS:
        if not (target in REQUIRED or target in cmap.overridden):
            continue
        tried = cmap.candidates(target)
        if any(n.lower() in index for n in tried):
            continue
        hint = next((h for h in (close_matches(n, file_names) for n in tried) if h), "")
        missing.append(f"no channel for {target!r} (tried {', '.join(tried)}){hint}")
    if not missing:
        return
    raise DataError(
        f"the file {p} lacks {len(missing)} required channel(s): {'; '.join(missing)}; "
        "name the file's channels with a channel_map entry (target: file channel) or add "
        "them to the OpenFAST output list."
    )
