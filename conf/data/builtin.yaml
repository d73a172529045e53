# The built-in reduced-physics simulator of the IEA-15MW on VolturnUS-S (an approximation of
# OpenFAST; see workbench/data/simulate/model.py). Records are cached on disk.
source: builtin
current: null     # m/s; overrides the DLC's current (none by default, see README)
use_cache: true
