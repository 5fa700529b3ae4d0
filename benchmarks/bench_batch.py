# Copyright 2026 grasp_planner_ros maintainers
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""
Benchmark ``grasp-planner batch`` (issue 16): objects per second against a plain loop.

The issue's targets, on a generated collection of at least 500 objects: at one worker at
most 10 % overhead over a plain loop over ``plan_grasp``; at two workers on two cores at
least 1.8x the rate; the peak memory of a worker bounded by the largest object, not by the
collection.

Run ``.venv/bin/python benchmarks/bench_batch.py [--objects N] [--tiny N] [--repeats R]
[--seed S] [--chunk-size N] [--keep DIR] [--out PATH]``; prints Markdown tables and writes
them to ``docs/bench_batch.md`` (or ``--out``).  On the collection of
:mod:`_batch_collection` (``--objects`` rows; ``--keep DIR``: written to DIR and kept):

1. Rates: the plain loop (:func:`~grasp_planner_ros.batch.task.plan_object` over every row
   in this process, at one planner thread as in a worker, and at the default threads), and
   :func:`run_batch` on ``local`` and on ``dask`` (its LocalCluster) at 1 and 2 workers:
   rows / ``summary.elapsed_s``, and ``summary.start_s``.  Configurations alternate within
   each of ``--repeats`` rounds; the tables quote medians.
2. Memory: ``summary.peaks_kb`` of those runs, against fresh workers that planned only the
   smallest object, only the largest, and two rows of every class then the largest.
3. Per-task costs: the rates on ``--tiny`` 3-point triangles of the plain loop, ``local``
   at 1 worker and ``dask`` at 1 worker in tasks of 1 and 16 objects; the bytes per row of
   the Parquet and JSONL tables; the pickled size of a task and of a row; the rate at
   which the driver hashes the collection's files.
4. Checks: every run's rows, sorted on (path, setting), equal the plain loop's in every
   column but :data:`~grasp_planner_ros.batch.schema.TIMING_COLUMNS`.

The full run (500 rows, 300 triangles, 3 repeats) takes three to four minutes on two idle
cores; keep it to a quiet machine (``--objects 40 --repeats 1`` for a quick look).
"""

import argparse
import collections
import datetime
import importlib.util
import io
import os
from pathlib import Path
import pickle
import shutil
import statistics
import tempfile
import time

# As in a batch worker (sandbox.WORKER_ENV): one planner thread, one BLAS thread; set
# before numpy and the package are imported.
os.environ.update({'GRASP_PLANNER_THREADS': '1', 'OMP_NUM_THREADS': '1',
                   'OPENBLAS_NUM_THREADS': '1', 'MKL_NUM_THREADS': '1'})

from _batch_collection import (compare, composition_lines, identities,  # noqa: E402
                               make_collection, make_tiny_collection, warm_sample,
                               write_manifest)
from _bench_rows import commit_text, load_text, machine_text  # noqa: E402
from grasp_planner_ros.batch import read_rows, run_batch  # noqa: E402
from grasp_planner_ros.batch.command import content_hash, PART_ROWS  # noqa: E402
from grasp_planner_ros.batch.schema import empty_row  # noqa: E402
from grasp_planner_ros.batch.store import Table  # noqa: E402
from grasp_planner_ros.batch.task import plan_object  # noqa: E402
from grasp_planner_ros.core.prism.threads import THREADS_ENV  # noqa: E402
import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
OVERHEAD_TARGET = 0.10      # one worker: at most this overhead over the plain loop
SPEEDUP_TARGET = 1.8        # two workers: at least this many times the rate
MEMORY_SLACK = 1.05         # a worker's peak at most this times the reference worker's
#: Objects per Dask task in the per-task runs.
TINY_CHUNKS = (1, 16)
#: Passes of the hashing measurement (the median is quoted).
HASH_PASSES = 3
#: A run's key: (engine, workers, Dask chunk size); the plain loop's: (PLAIN, threads, None).
PLAIN = 'plain loop'
PLAIN_1 = (PLAIN, '1 thread', None)
_MIB = 1024.0


# ---------------------------------------------------------------------------------------------
# Runs.

def plain_loop(work, threads='1 thread'):
    """Plan every row here; return (seconds, rows).  *threads* 'default' unsets THREADS_ENV."""
    saved = os.environ.pop(THREADS_ENV) if threads == 'default' else None
    try:
        start = time.perf_counter()
        rows = [dict(empty_row(), **ident, **plan_object(ident['path'], setting))
                for ident, setting in work]
        seconds = time.perf_counter() - start
    finally:
        if saved is not None:
            os.environ[THREADS_ENV] = saved
    return seconds, rows


def engine_run(inputs, table, key):
    """Run one batch of *key* = (engine, workers, chunk) into a fresh table; (measure, rows)."""
    engine, workers, chunk_size = key
    start = time.monotonic()
    summary = run_batch([str(x) for x in inputs], str(table), engine=engine, workers=workers,
                        chunk_size=chunk_size, overwrite=True, progress=io.StringIO(),
                        out=False)
    wall = time.monotonic() - start
    rows = read_rows(str(table))
    shutil.rmtree(table)
    return {'elapsed': summary.elapsed_s, 'start': summary.start_s, 'wall': wall,
            'peaks': list(summary.peaks_kb)}, rows


def run_name(key):
    """Return a run's name in the tables: 'local, 2 workers', 'plain loop (1 thread)'."""
    engine, workers, chunk_size = key
    if engine == PLAIN:
        return f'{PLAIN} ({workers})'
    name = f'{engine}, {workers} worker' + ('s' if workers > 1 else '')
    return name + (f', tasks of {chunk_size}' if chunk_size else '')


def run_rounds(keys, inputs, work, folder, repeats, threads=('1 thread',)):
    """
    Run the plain loop at each of *threads*, then each engine of *keys*, *repeats* times.

    Returns ({key: [measures]}, the plain loop's rows); ``rows_ok`` of a measure: '' or how
    its rows differ from the plain loop's.
    """
    runs, reference = {}, None
    for _ in range(repeats):
        for count in threads:
            seconds, rows = plain_loop(work, count)
            reference = reference or rows
            _record(runs, (PLAIN, count, None), {'elapsed': seconds, 'wall': seconds},
                    rows, reference)
        for key in keys:
            measure, rows = engine_run(inputs, folder / 'table', key)
            _record(runs, key, measure, rows, reference)
    return runs, reference


def _record(runs, key, measure, rows, reference):
    measure['rows_ok'] = compare(rows, reference)
    runs.setdefault(key, []).append(measure)
    start = f', start-up {measure["start"]:.2f} s' if 'start' in measure else ''
    print(f'  {run_name(key)}: {len(rows) / measure["elapsed"]:.1f} objects/s{start}'
          + (f'; ROWS DIFFER: {measure["rows_ok"]}' if measure['rows_ok'] else ''), flush=True)


def alone_peaks(work, reference, classes, folder):
    """
    Return (what, peak KiB) of fresh local workers given a few rows alone.

    The object of fewest vertices (every row of it: the baseline), the object of most,
    and that one after two rows of every class (every code path imported).
    """
    def peak(rows):
        manifest = write_manifest(folder / 'alone.csv', rows)
        summary = run_batch([str(manifest)], str(folder / 'table'), workers=1, overwrite=True,
                            progress=io.StringIO(), out=False)
        return max(summary.peaks_kb)
    counts = {r['path']: r['vertex_count'] or 0 for r in reference}
    small, large = (pick(counts, key=lambda p: (counts[p], p)) for pick in (min, max))
    out = [(f'only the {label} object ({Path(path).name}, {counts[path]} vertices)',
            peak([w for w in work if w[0]['path'] == path]))
           for label, path in (('smallest', small), ('largest', large))]
    rows = warm_sample(work, classes) + [w for w in work if w[0]['path'] == large]
    return out + [('two rows of every class, then the largest object', peak(rows))]


# ---------------------------------------------------------------------------------------------
# Per-task costs.

def tiny_runs(args, folder, dask_ok):
    """Return the rounds of the plain loop and the engines on --tiny triangles, and the count."""
    tiny = make_tiny_collection(folder / 'tiny', args.tiny)
    work = identities([tiny])
    plain_loop(work[:20])                                  # first calls: untimed
    keys = [('local', 1, None)] + [('dask', 1, c) for c in TINY_CHUNKS if dask_ok]
    runs, _ = run_rounds(keys, [tiny], work, folder, args.repeats)
    return runs, len(work)


def table_bytes(rows, path):
    """Write *rows* as a table at *path* in parts of PART_ROWS; return (bytes per row, parts)."""
    table = Table(str(path), overwrite=True)
    table.create()
    for start in range(0, len(rows), PART_ROWS):
        table.write_part(rows[start:start + PART_ROWS])
    table.close()
    parts = [p for p in path.iterdir() if p.name.startswith('part-')]
    return sum(p.stat().st_size for p in parts) / len(rows), len(parts)


def _pickled(values):
    sizes = [len(pickle.dumps(v, protocol=pickle.HIGHEST_PROTOCOL)) for v in values]
    return statistics.median(sizes), max(sizes)


def result_sizes(work, reference, folder):
    """
    Return the sizes of the main collection's results (bytes).

    ``parquet`` and ``jsonl``: (bytes per row on disk, parts) of its rows written as a
    table; ``task`` and ``row``: (median, max) pickled size of an ``(index, path,
    setting)`` task as the driver makes it and of a row dict as ``read_rows`` returns it.
    """
    out = {'parquet': table_bytes(reference, folder / 'sizes'),
           'jsonl': table_bytes(reference, folder / 'sizes.jsonl')}
    out['task'] = _pickled((i, os.path.abspath(ident['path']), setting)
                           for i, (ident, setting) in enumerate(work))
    out['row'] = _pickled(read_rows(str(folder / 'sizes')))
    return out


def hash_rate(files):
    """Return (bytes, MB/s) of ``content_hash`` over *files*, one thread, median pass."""
    total = sum(os.path.getsize(p) for p in files)
    seconds = []
    for _ in range(HASH_PASSES):
        start = time.perf_counter()
        for path in files:
            content_hash(path)
        seconds.append(time.perf_counter() - start)
    return total, total / statistics.median(seconds) / 1e6


# ---------------------------------------------------------------------------------------------
# The tables.

def _median(measures, key):
    return statistics.median(m[key] for m in measures)


def _rate(runs, key, n):
    return n / _median(runs[key], 'elapsed') if key in runs else None


def _cell(value, fmt):
    return '-' if value is None else format(value, fmt)


def _mib(kb):
    return format(kb / _MIB, '.0f')


def _rows_equal(measures):
    misses = [m['rows_ok'] for m in measures if m['rows_ok']]
    if misses:
        return f'**no** ({len(misses)} of {len(measures)} runs: {misses[0]})'
    return f'yes ({len(measures)} runs)'


def rate_table(runs, n):
    """Return the Markdown lines of the rates table."""
    plain = _rate(runs, PLAIN_1, n)
    lines = ['| run | objects/s | / plain loop | elapsed s | start-up s | rest of the call s | '
             'rows equal the plain loop |', '|' + '---|' * 7]
    for key, measures in runs.items():
        rate = _rate(runs, key, n)
        start = _median(measures, 'start') if key[0] != PLAIN else None
        rest = None if start is None else statistics.median(
            m['wall'] - m['start'] - m['elapsed'] for m in measures)
        lines.append(f'| {run_name(key)} | {rate:.1f} | {rate / plain:.2f} | '
                     f'{_median(measures, "elapsed"):.2f} | {_cell(start, ".2f")} | '
                     f'{_cell(rest, ".2f")} | {_rows_equal(measures)} |')
    return lines


def _verdict(ok):
    return 'met' if ok else '**missed**'


def target_lines(runs, n):
    """Return the sentences on the rate targets, one per engine and worker count."""
    plain = _rate(runs, PLAIN_1, n)
    out = []
    for engine in dict.fromkeys(k[0] for k in runs if k[0] != PLAIN):
        one, two = (_rate(runs, k, n) for k in runs if k[0] == engine and k[1] in (1, 2))
        overhead = plain / one - 1.0
        out.append(f"- **{engine}, 1 worker**: {one:.1f} objects/s against the plain loop's "
                   f'{plain:.1f}: overhead {100 * overhead:+.1f} % (target at most '
                   f'{100 * OVERHEAD_TARGET:.0f} %): {_verdict(overhead <= OVERHEAD_TARGET)}.')
        out.append(f'- **{engine}, 2 workers**: {two:.1f} objects/s = {two / plain:.2f}x the '
                   f'plain loop (target at least {SPEEDUP_TARGET:g}x): '
                   f'{_verdict(two / plain >= SPEEDUP_TARGET)}; {two / one:.2f}x its own '
                   'rate at 1 worker.')
    return out


def memory_lines(runs, alone):
    """Return the memory table's lines and the sentence on the memory target."""
    (_, base), (_, largest), (_, classes) = alone

    def line(what, processes, peak):
        return (f'| {what} | {processes} | {_mib(peak)} | {_mib(peak - base)} | '
                f'{peak / largest:.2f} | {peak / classes:.2f} |')
    lines = ['| worker planned | workers | peak RSS (VmHWM) MiB | over the baseline MiB | '
             '/ largest alone | / every class, then the largest |', '|' + '---|' * 6]
    lines += [line(what, 1, peak) for what, peak in alone]
    worst = 0.0
    for key, measures in runs.items():
        if key[0] != PLAIN:
            peak = max(max(m['peaks']) for m in measures)
            worst = max(worst, peak / classes)
            lines.append(line(f'the whole collection: {run_name(key)}',
                              max(len(m['peaks']) for m in measures), peak))
    return lines, (
        f'**Memory**: the largest per-worker peak over the whole collection is '
        f'{worst:.2f}x the peak of a fresh worker that planned two rows of every class and '
        f'then the largest object (target at most {MEMORY_SLACK:g}x): '
        f'{_verdict(worst <= MEMORY_SLACK)}; {worst * classes / largest:.2f}x that of a '
        'worker that planned only the largest object (which imports fewer modules).')


def cost_lines(tiny, tiny_n, sizes, hashing):
    """Return the Markdown lines of the per-task costs table."""
    plain = _rate(tiny, PLAIN_1, tiny_n)
    lines = ['| measure | value | detail |', '|---|---|---|',
             f'| plain loop on {tiny_n} triangles | {plain:.0f} objects/s | '
             f'{1e3 / plain:.2f} ms per object |']
    for key in tiny:
        if key[0] != PLAIN:
            rate = _rate(tiny, key, tiny_n)
            lines.append(f'| {run_name(key)}: overhead | {1e3 / rate - 1e3 / plain:.2f} ms per '
                         f'object | {rate:.0f} objects/s; rows equal the plain loop: '
                         f'{_rows_equal(tiny[key])} |')
    for fmt in ('parquet', 'jsonl'):
        per_row, parts = sizes[fmt]
        lines.append(f'| {fmt} table, bytes per row | {per_row:.0f} B | {parts} part(s) of up '
                     f'to {PART_ROWS} rows |')
    for what in ('task', 'row'):
        median, largest = sizes[what]
        lines.append(f'| pickled {what} | {median:.0f} B | median; largest {largest} B |')
    total, rate = hashing
    lines.append(f'| driver hashing (`content_hash`) | {rate:.0f} MB/s | {total / 1e6:.1f} MB '
                 f'of files, one thread, median of {HASH_PASSES} passes |')
    return lines


# ---------------------------------------------------------------------------------------------
# The document.

def _header(args, facts):
    chunk = f' --chunk-size {args.chunk_size}' if args.chunk_size else ''
    return [
        '# Batch planning: objects per second and memory per worker (issue 16)', '',
        f'{facts["date"]}; {machine_text()}; commit {commit_text(ROOT)}; numpy '
        f'{np.__version__}; load average at the start {facts["load0"]}, at the end '
        f'{load_text()}; whole run {time.perf_counter() - facts["t0"]:.0f} s.  Generated by '
        f'`benchmarks/bench_batch.py --objects {args.objects} --tiny {args.tiny} --repeats '
        f'{args.repeats} --seed {args.seed}{chunk}`.', '',
        f'A collection of {facts["n"]} rows ({facts["files"]} files, {facts["mb"]:.1f} MB; '
        f'statuses in the plain loop: {facts["statuses"]}) planned by a plain loop in one '
        'process and by `run_batch` on each engine, Dask tasks '
        + (f'of {args.chunk_size} object(s)' if args.chunk_size else
           'sized by the engine (about 0.5 s of planning each, from the rows so far)')
        + f'.  Each configuration ran {args.repeats} time(s), '
        'alternating with the others; the rates are the medians.  The targets (issue 16): '
        f'one worker at most {100 * OVERHEAD_TARGET:.0f} % overhead over the plain loop; two '
        f'workers on two cores at least {SPEEDUP_TARGET:g}x its rate; the peak memory of a '
        'worker bounded by the largest object, not by the collection.', '']


RATES_TEXT = (
    "objects/s = rows / elapsed s.  Plain loop: `task.plan_object` (load, plan, the row's "
    'columns) over every row in this process, after an untimed warm-up of two rows per class, '
    "with `GRASP_PLANNER_THREADS=1` as in a worker; and once at the library's default threads "
    '(BLAS stays at one thread).  Engines: `run_batch` into a fresh Parquet table; elapsed s '
    "= `summary.elapsed_s`, from the end of the engine's start-up to its last row; start-up s "
    '= `summary.start_s` (the workers started, their imports and warm-up plans of a square '
    'and a cube; for dask also the LocalCluster and its sandboxes); rest of the call s = the '
    'rest of the `run_batch` call (expanding and hashing the inputs, the last part, the '
    'shut-down).  Rows equal = every column but `elapsed_ms` and `plan_ms`, on (path, '
    'setting)-sorted rows.')
MEMORY_TEXT = (
    'peak RSS = `summary.peaks_kb`: the VmHWM each worker process reads from '
    '/proc/self/status after each object, the largest over its processes (and, for the whole '
    'collection, over the repeats).  The first three rows are fresh local workers given a few '
    'rows alone: the object of fewest vertices (every row of it; the baseline: imports and '
    'warm-up alone), the object of most vertices, and that object after two rows of every '
    'class (every code path and its lazy imports loaded).')
COSTS_TEXT = (
    'For the paragraph on many machines.  Overhead: a batch of 3-point triangles (distinct '
    'bytes, so none is skipped), whose plans cost next to nothing, at 1 worker; overhead = 1 '
    '/ engine rate - 1 / plain loop rate (the rates as above; all but the last part is '
    "written inside elapsed s).  Table bytes: the plain loop's rows of the main collection "
    "written with the batch's own `Table.write_part`, the part files' bytes / rows.  "
    'Pickled: `pickle.dumps` (highest protocol) of each `(index, path, setting)` task of the '
    'main collection and of each row dict `read_rows` returns.  Hashing: '
    '`command.content_hash` over the distinct files of the main collection, just written (in '
    'the page cache, not read from disk); the batch hashes in a few threads.')
COLLECTION_TEXT = (
    'Generated with `numpy.random.default_rng(seed)` (`benchmarks/_batch_collection.py`): '
    'builtins at random sizes per axis, noisy samples, and the meshes of `../shared/meshes` '
    'referenced in place by the manifest (several rows each, fingers and friction varied).  '
    "vertices = the rows' `vertex_count`; MB = the files' sizes; ms = the plain loop's "
    '`elapsed_ms`.')


def _notes(reference):
    ms = sorted(r['elapsed_ms'] for r in reference)
    n = len(ms)
    return [f'Per row in the plain loop: median {statistics.median(ms):.1f} ms, mean '
            f'{sum(ms) / n:.1f} ms, 90th percentile {ms[int(0.9 * (n - 1))]:.1f} ms, max '
            f'{ms[-1]:.0f} ms.']


def _doc(args, facts, results, tables, notes):
    runs, alone, tiny, sizes, hashing = results
    n = facts['n']
    memory_table, memory_verdict = memory_lines(runs, alone)
    return '\n'.join(
        _header(args, facts) + ['## Targets in this run', ''] + target_lines(runs, n)
        + ['- ' + memory_verdict, '', '## Rates', '', RATES_TEXT, ''] + rate_table(runs, n)
        + ['', '## Memory', '', MEMORY_TEXT, ''] + memory_table
        + ['', '## Per-task costs', '', COSTS_TEXT, ''] + cost_lines(*tiny, sizes, hashing)
        + ['', '## Collection', '', COLLECTION_TEXT, ''] + tables + ['', '## Notes', '']
        + [f'- {x}' for x in notes]) + '\n'


def _benchmark(args, folder, facts):
    notes = []
    manifest, classes = make_collection(folder, args.objects, args.seed, notes)
    work = identities([manifest])
    dask_ok = importlib.util.find_spec('distributed') is not None
    if not dask_ok:
        notes.append('dask.distributed is not installed: the dask rows are left out.')
    plain_loop(warm_sample(work, classes))           # imports and first calls: untimed
    print(f'{len(work)} rows in {folder}', flush=True)
    keys = [(engine, workers, args.chunk_size if engine == 'dask' else None)
            for engine in ('local', 'dask')[:1 + dask_ok] for workers in (1, 2)]
    runs, reference = run_rounds(keys, [manifest], work, folder, args.repeats,
                                 ('1 thread', 'default'))
    alone = alone_peaks(work, reference, classes, folder)
    print(f'per-task costs on {args.tiny} triangles', flush=True)
    tiny = tiny_runs(args, folder, dask_ok)
    files = sorted({ident['path'] for ident, _ in work})
    results = (runs, alone, tiny, result_sizes(work, reference, folder), hash_rate(files))
    statuses = collections.Counter(row['status'] for row in reference)
    facts.update(n=len(work), files=len(files),
                 statuses=', '.join(f'{k} {v}' for k, v in sorted(statuses.items())),
                 mb=sum(os.path.getsize(p) for p in files) / 1e6)
    return _doc(args, facts, results, composition_lines(work, reference, classes),
                notes + _notes(reference))


def main(argv=None):
    """Print the benchmark tables and write them to docs/bench_batch.md (or --out)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--out', type=Path, default=ROOT / 'docs' / 'bench_batch.md')
    parser.add_argument('--objects', type=int, default=500, help='rows of the collection')
    parser.add_argument('--tiny', type=int, default=300, help='triangles of the per-task runs')
    parser.add_argument('--repeats', type=int, default=3)
    parser.add_argument('--seed', type=int, default=2026)
    parser.add_argument('--chunk-size', type=int,
                        help="objects per Dask task (default: the engine's own sizing)")
    parser.add_argument('--keep', type=Path, metavar='DIR',
                        help='write the collection and tables to DIR and keep them')
    args = parser.parse_args(argv)
    if args.objects < 10 or args.tiny < 20 or args.repeats < 1 or (args.chunk_size or 1) < 1:
        parser.error('--objects must be at least 10, --tiny 20, --repeats and --chunk-size 1')
    facts = {'t0': time.perf_counter(), 'load0': load_text(),
             'date': datetime.date.today().isoformat()}
    if args.keep:
        args.keep.mkdir(parents=True, exist_ok=True)
        text = _benchmark(args, args.keep.resolve(), facts)
    else:
        with tempfile.TemporaryDirectory(prefix='bench_batch-') as folder:
            text = _benchmark(args, Path(folder), facts)
    print(text, flush=True)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(text)


if __name__ == '__main__':
    main()
