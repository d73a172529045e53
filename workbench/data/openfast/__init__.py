"""Reading real OpenFAST output files (``.out`` text, ``.outb`` binary) into workbench records.

A record is the dataset of :func:`workbench.data.schema.make_record`: the 16 states and 2
inputs of method.md section 1 in canonical units on an exact 40 Hz grid, plus any auxiliary
channels the file has. :func:`read_openfast` reads one file; :func:`openfast_folder_record`
maps a folder of per-DLC files (``DLC1.outb``, ``DLC2.outb``, ...) onto the DLC matrix.

Modules:

* :mod:`~workbench.data.openfast.channels` which file channels feed which target
  (:data:`DEFAULT_ALIASES`, :class:`ChannelMap`, :func:`split_channel`);
* :mod:`~workbench.data.openfast.units` unit spellings and conversion (:func:`unit_factor`);
* :mod:`~workbench.data.openfast.readers` the ``.out``/``.outb`` parsers
  (:func:`read_openfast_channels`);
* :mod:`~workbench.data.openfast.resample` the 40 Hz grid and resampling onto it;
* :mod:`~workbench.data.openfast.record` the record of a file and of a DLC folder.

Every choice made while reading (which file channel fed which target, unit conversion,
resampling, how each derivative was obtained) is recorded in the dataset and variable
attributes.
"""

from workbench.data.openfast.channels import DEFAULT_ALIASES, ChannelMap, split_channel
from workbench.data.openfast.readers import read_openfast_channels
from workbench.data.openfast.record import openfast_folder_record, read_openfast
from workbench.data.openfast.units import unit_factor

__all__ = [
    "DEFAULT_ALIASES",
    "ChannelMap",
    "openfast_folder_record",
    "read_openfast",
    "read_openfast_channels",
    "split_channel",
    "unit_factor",
]
