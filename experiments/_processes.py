"""Each case of an experiment in a Python process of its own, a few at a time (shared by the
experiment scripts that take ``--case NAME``): a fresh process per case keeps one case's
compilation caches and memory out of the next, and two processes use the two cores."""
from __future__ import annotations

import json
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor


def add_case_arguments(parser, cases):
    """The options of this protocol on ``parser``: --case NAME (run one case in this process and
    print its JSON, what `run_cases` calls), --cases (default: all of ``cases``) and --jobs."""
    names = sorted(cases)
    parser.add_argument("--case", choices=names, help="run one case in this process and print its JSON")
    parser.add_argument("--cases", nargs="+", choices=names, default=names,
                        help="run these (default: all) and merge them into the existing JSON")
    parser.add_argument("--jobs", type=int, default=2)


def run_cases(script, names, jobs: int = 2, extra_args=()):
    """Yield ``(name, case)`` in the order of ``names``, running ``python script --case NAME
    *extra_args`` ``jobs`` at a time; ``case`` is the JSON on the last line of its stdout."""
    def one(name):
        out = subprocess.run([sys.executable, str(script), "--case", name, *extra_args],
                             capture_output=True, text=True, check=True)
        return name, json.loads(out.stdout.strip().splitlines()[-1])

    with ThreadPoolExecutor(jobs) as pool:
        yield from pool.map(one, names)
