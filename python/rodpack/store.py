"""Reading a campaign's store (the layout of schemas/results.md) into pandas, with h5py only.

`open(store)` reads `campaign.h5`'s index and, through its links, every job file once, and gives a
`Campaign`: `.jobs`, one row per job in plan order, `.series(job)`, `.cycles(job)`, `.packing(job)`,
`.report`. Nothing is written. Re-open the store to see jobs that finished since.

A job file that cannot be read (a truncated copy, a full disk), or that is another job's (its `id` or
the hash of its `canonical_parameters` is not the id its name gives), does not stop the others: its row
has the index's parameters, status `corrupt` and a diagnosis naming the file, and a `UserWarning` names
it with the `rodpack campaign run` that sets it aside (`jobs/corrupt/`) and computes the job again.

`series(job)` and `cycles(job)` raise `StoreError` for a job that has no such series (`series` on a
packing, `cycles` on anything but an oscillation), as for a job with no file yet.

Column names of `.jobs` (every attribute the store holds becomes a column, so new parameters and
results arrive without a code change):

- `id`, `kind`, `status`, `diagnosis`, `warnings` (the bounds of a healthy run the job crossed, one per
  line; empty when none), `campaigns` (the spec hashes of the campaign files that asked for the job, one
  space between; `.campaigns` lists them with their names and texts; empty for a job file no record names)
- every parameter of the job under its own name (`mu`, `strain_rate`, `packing`: the packing's id, ...)
- on shear rows, every parameter of their packing under its own name (`alpha`, `phi`, `n`, `seed`,
  `fire_tolerance`); one the shear job has itself (`precision`, a quasistatic job's `fire_tolerance`)
  comes as `packing_<name>`
- every headline result of the job under its own name (`modulus`, `crossover_strain`, `contact_number`,
  ...); one whose name is also a parameter's comes as `result_<name>` (as in the index)
- on shear rows, every headline result of their packing as `packing_<name>` (`packing_contact_number`
  is the packing's `z`, `packing_jammed`, `packing_pressure`, ...)
- `cost_<name>` for the `/cost` attributes (`cost_wall_seconds`, `cost_backend`, ...) and
  `indicator_<name>` for the `/indicators` numbers (`indicator_energy_balance_relative`, ...)

Types: strings are `str`; a number the store wrote as an integer attribute is an integer; so is every
field named in `INTEGER_FIELDS`, and every field in `FLAG_FIELDS` is a bool (the store writes results
and costs as f64 attributes, 0/1 for flags). A column with gaps (a parameter only some kinds have) uses
pandas' nullable `Int64` / `boolean`; missing numbers are NaN, missing text is None.
"""
from __future__ import annotations

import dataclasses
import hashlib
import math
import pathlib
import warnings
from typing import Any, Optional, Union

import h5py
import numpy as np
import pandas as pd

# Fields that hold whole numbers although the store may write them as f64 attributes: parameters
# (crates/campaign/src/jobs.rs, `Value::Int`), results and costs (crates/campaign/src/records.rs).
# A prefixed column (`packing_rattlers`, `cost_steps`) is matched by the name after its prefix.
INTEGER_FIELDS = frozenset({"n", "seed", "per_decade", "linear", "cycles", "samples_per_cycle", "rattlers", "steps", "threads", "sliding_contacts", "fire_iterations", "iterations", "pressure_rescales"})
# Fields that are yes/no flags, written as 0.0 / 1.0.
FLAG_FIELDS = frozenset({"jammed", "fire_converged", "all_converged", "overlap_unphysical", "pressure_converged", "pressure_start_shared"})
# Column prefixes of the joined groups, stripped before looking a name up in the lists above.
PREFIXES = ("packing_", "result_", "cost_", "indicator_")
# The groups of a job file whose attributes become columns, with their column prefix.
GROUP_PREFIX = {"cost": "cost_", "indicators": "indicator_"}
# Indicators as stores written before named them, and their names now (crates/store/src/indicators.rs,
# `RENAMED`): read under the new name, in `.jobs` (`indicator_<name>`) and `.report`, so an older store reads
# as one written now. `time_step_over_network_limit` (the step over the stability limit measured on the
# contact network) was stored as `time_step_over_limit`, the name of the campaign key that asks for a step.
RENAMED_INDICATORS = {"time_step_over_limit": "time_step_over_network_limit"}

JobRef = Union[str, pd.Series, pd.DataFrame, dict]


class StoreError(Exception):
    """A store that cannot be read as schemas/results.md lays it out (the message names the file)."""


@dataclasses.dataclass(repr=False)
class Packing:
    """A relaxed packing's arrays (units of the small diameter): rod `i` is the segment
    `positions[i] + s axes[i]`, `|s| <= lengths[i]/2`, of diameter `diameters[i]`, in a periodic box
    `box` (edges along x, y, z)."""

    id: str
    positions: np.ndarray  # (N, 3)
    axes: np.ndarray  # (N, 3), unit vectors
    diameters: np.ndarray  # (N,)
    lengths: np.ndarray  # (N,)
    box: np.ndarray  # (3,)

    @property
    def n(self) -> int:
        return len(self.diameters)

    @property
    def volume_fraction(self) -> float:
        """`phi = sum_i (pi a_i^2 l_i + 4/3 pi a_i^3) / V_box` (MODEL.md)."""
        a = self.diameters / 2
        return float(np.sum(math.pi * a**2 * self.lengths + 4 / 3 * math.pi * a**3) / np.prod(self.box))

    def __repr__(self) -> str:
        # the arrays by their shapes only: a packing has thousands of rods
        box = " x ".join(f"{x:.6g}" for x in self.box)
        return f"<Packing {self.id}: {self.n} rods in a box {box}, phi {self.volume_fraction:.6g}>"


def _plain(value: Any) -> Any:
    """An attribute value as a Python scalar: str, int, bool or float."""
    if isinstance(value, bytes):
        return value.decode()
    if isinstance(value, (np.bool_, bool)):
        return bool(value)
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.floating):
        return float(value)
    if isinstance(value, np.ndarray) and value.shape == ():
        return _plain(value[()])
    return value


def _attrs(group: Optional[h5py.Group]) -> dict:
    return {} if group is None else {k: _plain(v) for k, v in group.attrs.items()}


def _base(name: str) -> str:
    for p in PREFIXES:
        if name.startswith(p):
            return name[len(p):]
    return name


def _strings(ds: h5py.Dataset) -> list:
    return list(ds.asstr()[()])


def _missing(v: Any) -> bool:
    return v is None or (isinstance(v, float) and math.isnan(v))


def _typed_column(name: str, values: list) -> pd.Series:
    """One column with the type its field has (see the module page)."""
    present = [v for v in values if not _missing(v)]
    base = _base(name)
    gaps = len(present) < len(values)
    if present and all(isinstance(v, str) for v in present):
        return pd.Series([v if isinstance(v, str) else None for v in values], name=name)
    if not all(isinstance(v, (int, float, bool)) for v in present):
        return pd.Series(values, dtype=object, name=name)
    if base in FLAG_FIELDS or (present and all(isinstance(v, bool) for v in present)):
        flags = [None if _missing(v) else bool(v) for v in values]
        return pd.Series(flags, dtype="boolean" if gaps else bool, name=name)
    whole = all(isinstance(v, int) or float(v).is_integer() for v in present)
    if whole and (base in INTEGER_FIELDS or (present and all(isinstance(v, int) for v in present))):
        ints = [None if _missing(v) else int(v) for v in values]
        return pd.Series(ints, dtype="Int64" if gaps else np.int64, name=name)
    return pd.Series([math.nan if _missing(v) else float(v) for v in values], dtype=float, name=name)


def _job_ref(job: JobRef) -> str:
    """A job's id from an id, a row of `.jobs`, a one-row frame or a dict with `id`."""
    if isinstance(job, str):
        return job
    if isinstance(job, pd.DataFrame):
        if len(job) != 1:
            raise ValueError(f"expected one job, got a frame of {len(job)} rows; select one row (e.g. .iloc[0])")
        return str(job["id"].iloc[0])
    if isinstance(job, (pd.Series, dict)):
        return str(job["id"])
    raise TypeError(f"a job is an id, a row of .jobs or a one-row frame, not {type(job).__name__}")


class Campaign:
    """A campaign's store, read once (see the module page for the columns of `.jobs`)."""

    def __init__(self, root: pathlib.Path, campaign: Optional[str] = None):
        self.root = root
        self.index_path = root / "campaign.h5"
        if not self.index_path.exists():
            jobs = root / "jobs"
            started = jobs.is_dir() and any(p.suffix in (".h5", ".claim", ".tmp") for p in jobs.iterdir())
            if started:
                raise StoreError(
                    f"{self.index_path}: no campaign index yet: a run has begun (see {jobs}) and writes the index "
                    "as its first job ends; open the store again then (`rodpack campaign status FILE` shows how far it is)"
                )
            raise StoreError(f"{self.index_path}: no campaign index; run `rodpack campaign run FILE` to make the store")
        with h5py.File(self.index_path, "r") as f:
            self.name = _plain(f.attrs.get("name", ""))
            self.spec = _plain(f.attrs.get("spec", ""))
            self.spec_hash = _plain(f.attrs.get("spec_hash", ""))
            if "index" not in f:
                raise StoreError(f"{self.index_path}: no `index` group (not a campaign store?)")
            rows = self._rows(f)
            self.report = self._report(f)
            self.campaigns = self._campaigns(f)
        self.jobs = self._frame(rows)
        if campaign is not None:
            self.jobs = self.jobs[self.asked_by(campaign)].reset_index(drop=True)

    def asked_by(self, campaign: str) -> pd.Series:
        """Whether each row of `.jobs` was asked for by `campaign`: a campaign file's `spec_hash` (or a unique
        prefix of it) or its `name`, as in `.campaigns`. A `ValueError` names the campaigns where none matches."""
        known = self.campaigns
        match = known[(known["name"] == campaign) | known["spec_hash"].str.startswith(campaign)]
        if match.empty:
            listed = ", ".join(f"{h} ({n})" for h, n in zip(known["spec_hash"], known["name"])) or "none recorded"
            raise ValueError(f"no campaign {campaign!r} ran on {self.root}: its campaigns are {listed}")
        hashes = set(match["spec_hash"])
        return self.jobs["campaigns"].map(lambda asked: bool(hashes & set((asked or "").split())))

    def _campaigns(self, f: h5py.File) -> pd.DataFrame:
        """The campaign files that ran on the store (`campaigns/` of the index): `spec_hash`, `name`,
        `first_run`, `spec` (the file's text), oldest first."""
        rows = []
        for spec_hash, g in f.get("campaigns", {}).items():
            rows.append({"spec_hash": spec_hash, **{k: _plain(g.attrs.get(k, "")) for k in ("name", "first_run", "spec")}})
        frame = pd.DataFrame(rows, columns=["spec_hash", "name", "first_run", "spec"])
        return frame.sort_values(["first_run", "spec_hash"]).reset_index(drop=True)

    # -- reading ---------------------------------------------------------------------------------
    def _rows(self, f: h5py.File) -> list:
        index = f["index"]
        ids = _strings(index["id"])
        columns = {}
        for name, ds in index.items():
            if name in ("id", "kind", "status", "depends_on", "campaigns"):
                continue
            columns[name] = ds.asstr()[()] if ds.dtype.kind in "OSU" else ds[()]
        kinds, statuses, depends = _strings(index["kind"]), _strings(index["status"]), _strings(index["depends_on"])
        # the campaign files that asked for each job (their spec hashes); an index from before the column: none
        asked = _strings(index["campaigns"]) if "campaigns" in index else [""] * len(ids)
        rows = []
        for k, ident in enumerate(ids):
            try:
                job = self._job_file(f, ident)
            except StoreError as unreadable:
                # one bad file stops no other job: its row is the index's, with why
                warnings.warn(f"{unreadable}; its row has the index's parameters and status 'corrupt'", stacklevel=3)
                job = {"status": "corrupt", "diagnosis": str(unreadable)}
            status = statuses[k]
            if job is None or "parameters" not in job:
                # no job file yet (pending), or one that cannot be read: the index's parameters, NaN (a
                # number) or empty (a text) where the job has none
                params = {n: _plain(v[k]) for n, v in columns.items() if not n.startswith("result_")}
                params = {n: v for n, v in params.items() if not _missing(v) and v != ""}
                if depends[k]:
                    params["packing"] = depends[k]
                job = {"status": "", "diagnosis": "", **(job or {})}
                job.update({"parameters": params, "results": {}, "cost": {}, "indicators": {}})
            rows.append(
                {
                    "id": ident,
                    "kind": kinds[k],
                    # the job file is written at every checkpoint and end, the index as each job ends
                    "status": job["status"] or status,
                    "campaigns": asked[k],
                    "diagnosis": job["diagnosis"],
                    "warnings": job["indicators"].pop("warnings", ""),
                    "_parameters": job["parameters"],
                    "_results": job["results"],
                    "_groups": {g: job[g] for g in GROUP_PREFIX},
                }
            )
        return rows

    def _job_file(self, f: h5py.File, ident: str) -> Optional[dict]:
        """A job file's groups through the index's external link (`None` where there is no file yet); a
        `StoreError` naming the file and the repair where it cannot be read or is another job's."""
        path = self.root / "jobs" / f"{ident}.h5"
        if not path.exists():
            return None
        repair = "`rodpack campaign run FILE` (FILE: this store's campaign file) moves it to jobs/corrupt/ and computes the job again"
        try:
            g = f["jobs"][ident]
            try:
                inside = _plain(g.attrs.get("id", ""))
                canonical = _plain(g.attrs.get("canonical_parameters", ""))
                out = {
                    "status": _plain(g.attrs.get("status", "")),
                    "diagnosis": _plain(g.attrs.get("diagnosis", "")),
                    "parameters": _attrs(g.get("parameters")),
                    "results": _attrs(g.get("results")),
                    "cost": _attrs(g.get("cost")),
                    "indicators": {RENAMED_INDICATORS.get(k, k): v for k, v in _attrs(g.get("indicators")).items()},
                }
            finally:
                g.file.close()
        except (KeyError, OSError, RuntimeError) as e:
            raise StoreError(f"{path}: not a readable job file ({e}); {repair}") from e
        # a job file is not trusted by its name (as `rodpack campaign run` checks it)
        if inside != ident or hashlib.sha256(str(canonical).encode()).hexdigest()[:16] != ident:
            raise StoreError(f"{path}: holds job {inside!r} (or parameters that are not job {ident}'s): renamed or copied from elsewhere; {repair}")
        return out

    def _report(self, f: h5py.File) -> Optional[pd.DataFrame]:
        if "report" not in f:
            return None
        try:
            r = f["report"]
        except (KeyError, OSError):
            return None
        data = {}
        for stored, ds in r.items():
            # the report's indicator columns are bare names (the campaign key is `setting_time_step_over_limit`)
            name = RENAMED_INDICATORS.get(stored, stored)
            values = _strings(ds) if ds.dtype.kind in "OSU" else [_plain(v) for v in ds[()]]
            data[name] = _typed_column(name, values) if name not in ("is_reference",) and not name.startswith("pareto_") else pd.Series(
                [bool(v) for v in values], dtype=bool, name=name
            )
        return pd.DataFrame(data)

    def _frame(self, rows: list) -> pd.DataFrame:
        by_id = {r["id"]: r for r in rows}
        param_names = set()
        for r in rows:
            param_names.update(r["_parameters"])
        # columns in this order of groups, each in the order the names first appear
        order = ["job", "parameters", "packing parameters", "results", "packing results", "cost", "indicators", "notes"]
        names: dict = {group: {} for group in order}
        records = []
        for r in rows:
            rec = {}

            def put(group, name, value):
                rec[name] = value
                names[group].setdefault(name, None)

            for k in ("id", "kind", "status", "campaigns"):
                put("job", k, r[k])
            for k, v in r["_parameters"].items():
                put("parameters", k, v)
            packing = by_id.get(r["_parameters"].get("packing", ""))
            if packing is not None:
                for k, v in packing["_parameters"].items():
                    put("packing parameters", f"packing_{k}" if k in r["_parameters"] else k, v)
            for k, v in r["_results"].items():
                put("results", f"result_{k}" if k in param_names else k, v)
            if packing is not None:
                for k, v in packing["_results"].items():
                    put("packing results", f"packing_{k}", v)
            for group, prefix in GROUP_PREFIX.items():
                for k, v in r["_groups"][group].items():
                    put(group, prefix + k, v)
            put("notes", "warnings", r["warnings"])
            put("notes", "diagnosis", r["diagnosis"])
            records.append(rec)
        columns = [n for group in order for n in names[group]]
        frame = pd.DataFrame({n: _typed_column(n, [rec.get(n) for rec in records]) for n in columns})
        frame.attrs["store"] = str(self.root)
        return frame

    def _open_job(self, job: JobRef) -> h5py.File:
        ident = _job_ref(job)
        path = self.root / "jobs" / f"{ident}.h5"
        if not path.exists():
            known = ident in set(self.jobs["id"])
            raise StoreError(f"{path}: " + ("the job has no file yet (it is pending)" if known else f"no job {ident} in this campaign"))
        return h5py.File(path, "r")

    # -- per job ---------------------------------------------------------------------------------
    def series(self, job: JobRef) -> pd.DataFrame:
        """A shear job's observables at every sample, one column each (`time`, `strain`, `shear_stress`,
        ...), in store order. `attrs["units"]` and `attrs["description"]` map each column to its unit and
        meaning; `attrs["id"]`, `attrs["kind"]` name the job. Per-cycle series of an oscillation are in
        `cycles(job)`."""
        return self._series(job, per_cycle=False)

    def cycles(self, job: JobRef) -> pd.DataFrame:
        """An oscillation's per-cycle series (`cycle_storage_modulus`, `cycle_loss_modulus`,
        `cycle_loop_work`, `cycle_dissipated`): one row per cycle, with `attrs` as in `series`. Any other
        job has no cycles: a `StoreError` says so (as `series` does for a packing)."""
        return self._series(job, per_cycle=True)

    def _series(self, job: JobRef, per_cycle: bool) -> pd.DataFrame:
        with self._open_job(job) as f:
            ident, kind = _plain(f.attrs.get("id", "")), _plain(f.attrs.get("kind", ""))
            if "series" not in f:
                raise StoreError(f"{f.filename}: a {kind} job has no series (only shear jobs have)")
            if per_cycle and kind != "oscillate":
                raise StoreError(f"{f.filename}: a {kind} job has no cycles (only oscillations have); its samples are in series()")
            g = f["series"]
            samples = len(g["time"]) if "time" in g else None
            data, units, description = {}, {}, {}
            for name, ds in g.items():
                if (len(ds) != samples) != per_cycle:
                    continue
                values = ds[()]
                if _base(name) in INTEGER_FIELDS and np.all(np.isfinite(values)):
                    values = values.astype(np.int64)
                data[name] = values
                units[name] = _plain(ds.attrs.get("units", ""))
                description[name] = _plain(ds.attrs.get("description", ""))
        frame = pd.DataFrame(data)
        frame.attrs.update({"id": ident, "kind": kind, "units": units, "description": description})
        return frame

    def packing(self, job: JobRef) -> Packing:
        """The arrays of a packing, given the packing or any shear job on it."""
        ident = _job_ref(job)
        row = self.jobs[self.jobs["id"] == ident]
        if len(row) and row["kind"].iloc[0] != "packing":
            ident = row["packing"].iloc[0]
        with self._open_job(ident) as f:
            if "packing" not in f:
                raise StoreError(f"{f.filename}: no packing arrays (status {_plain(f.attrs.get('status', ''))})")
            g = f["packing"]
            arrays = {name: g[name][()] for name in ("positions", "axes", "diameters", "lengths", "box")}
        return Packing(id=ident, **arrays)

    def done(self, kind: Optional[str] = None) -> pd.DataFrame:
        """The finished jobs (of one kind, if given)."""
        jobs = self.jobs[self.jobs["status"] == "done"]
        return jobs if kind is None else jobs[jobs["kind"] == kind]

    def __repr__(self) -> str:
        counts = self.jobs.groupby(["kind", "status"]).size()
        parts = ", ".join(f"{n} {k} {s}" for (k, s), n in counts.items())
        return f"<rodpack campaign {self.name!r} at {self.root}: {parts}>"


class Together:
    """Several stores read as one, for figures over studies kept apart (`python -m rodpack.figures A B`:
    the frictional packings beside the crossover study's). `.jobs` is their rows, a `store` column naming
    whose; `series`, `cycles` and `packing` read the job from the store that holds it. A job id is the hash
    of the job's parameters, so a job held by two stores is the same job, and the first store's is read."""

    def __init__(self, parts):
        self.parts = list(parts)
        if not self.parts:
            raise ValueError("together: no stores")
        self.name = " + ".join(c.name for c in self.parts)
        self.root = self.parts[0].root
        frames = [c.jobs.assign(store=str(c.root)) for c in self.parts]
        self.jobs = pd.concat(frames, ignore_index=True).drop_duplicates("id").reset_index(drop=True)
        self._holder = {}
        for c in self.parts:
            for ident in c.jobs["id"]:
                self._holder.setdefault(ident, c)

    def _of(self, job: JobRef):
        ident = _job_ref(job)
        if ident not in self._holder:
            raise StoreError(f"no job {ident} in the stores {', '.join(str(c.root) for c in self.parts)}")
        return self._holder[ident]

    def series(self, job: JobRef) -> pd.DataFrame:
        return self._of(job).series(job)

    def cycles(self, job: JobRef) -> pd.DataFrame:
        return self._of(job).cycles(job)

    def packing(self, job: JobRef) -> Packing:
        return self._of(job).packing(job)

    def __repr__(self) -> str:
        return f"<rodpack stores {self.name!r}: {len(self.jobs)} jobs>"


def together(*stores: Union[str, "pathlib.Path"], campaign: Optional[str] = None) -> Together:
    """The stores (folders or their `campaign.h5`, as `open` takes them) read as one ([`Together`])."""
    return Together([open(s, campaign) for s in stores])


def open(store: Union[str, "pathlib.Path"], campaign: Optional[str] = None) -> Campaign:  # noqa: A001 (rodpack.open, as the brief names it)
    """The campaign in `store`: its folder (the one with `campaign.h5` and `jobs/`) or its `campaign.h5`.

    `.jobs` holds every job file of the store, whichever campaign file asked for it (an earlier version of
    the file, another study run with `--store`); its `campaigns` column names the files that did (their spec
    hashes, `.campaigns` says which is which). `campaign` (a spec hash, a unique prefix or a name) keeps the
    rows that campaign file asked for."""
    root = pathlib.Path(store)
    if root.name == "campaign.h5":
        root = root.parent
    if not root.exists():
        raise StoreError(f"{root}: no such store folder (the `store:` of the campaign file, default runs/<name>)")
    return Campaign(root, campaign)

