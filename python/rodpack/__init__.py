"""rodpack for analysts: a campaign's store as pandas frames, and the paper's figures from any store.

    import rodpack
    c = rodpack.open("runs/quickstart")              # the store folder (or its campaign.h5)
    ramps = c.jobs.query("kind == 'ramp' and status == 'done' and mu == 1 and alpha == 5")
    s = c.series(ramps.iloc[0])                      # time, strain, shear_stress, ...; units in s.attrs
    p = c.packing(ramps.iloc[0])                     # the packing the ramp started from: positions, axes, ...

`python -m rodpack.figures STORE [STORE ...] --out DIR` draws the paper's figures from whatever the stores
hold (several: read as one, `rodpack.together`).
Modules: `rodpack.store` (reading; the column names of `.jobs`), `rodpack.analysis` (the fits behind
the figures), `rodpack.figures` (the figures). See python/README.md.
"""
from .store import FLAG_FIELDS, INTEGER_FIELDS, Campaign, Packing, StoreError, Together, open, together

__version__ = "0.1.0"
__all__ = ["open", "together", "Campaign", "Together", "Packing", "StoreError", "INTEGER_FIELDS", "FLAG_FIELDS"]
