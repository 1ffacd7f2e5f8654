"""`wdm_batch`: the headless batch runner's command line (the loop itself is wdm_core.batch).

    wdm_batch --experiment delta_adaptive --cycles 8 [--out DIR] [--set g1=0.008 ...] [--plant-set ...]
    wdm_batch --params base.yaml --params exp.yaml --cycles 4 --sweep g1=0.008,0.08 --sweep adaptation_units=rad,deg
    wdm_batch --summarize RUN [--markdown]     (= ros2 run wdm_bags summary RUN)
    wdm_batch --robustness ...          (wdm_experiments.robustness)

``--experiment NAME`` layers the experiment's params files (wdm_experiments.catalog); ``--params``
takes files by path or by name in the packages' config/ directories.  Exit code 2 on a bad configuration.
"""
from __future__ import annotations

import argparse
import itertools
import json
import os
import sys
from typing import Any, Optional, Sequence

from wdm_core import batch
from wdm_core.control import save_estimates_yaml
from wdm_core.errors import ConfigError
from wdm_experiments import robustness
from wdm_experiments.catalog import EXPERIMENTS, experiment_files, find_config


def _parse_sets(items: Sequence[str]) -> dict[str, Any]:
    import yaml
    out: dict[str, Any] = {}
    for item in items:
        if '=' not in item:
            raise ConfigError('set', f'expected key=value, got {item!r}')
        key, value = item.split('=', 1)
        out[key.strip()] = yaml.safe_load(value)
    return out


def summarize_run(run, markdown: bool = False) -> int:
    """The per-cycle summary of a recorded run (a run directory, bag directory or .mcap file), from its bag:
    wdm_bags' summary (prints it, writes summary.txt, summary.json, estimates.yaml beside the bag)."""
    from wdm_bags import summary
    return summary.main([str(run)] + (['--markdown'] if markdown else []))


def main(argv: Optional[Sequence[str]] = None) -> int:
    """CLI entry point (console script ``wdm_batch``); returns the exit code (2 = bad configuration)."""
    ap = argparse.ArgumentParser(prog='wdm_batch', description=batch.__doc__.split('\n\n')[0])
    ap.add_argument('--experiment', help=f'one of {", ".join(EXPERIMENTS)} (its params files)')
    ap.add_argument('--params', action='append', default=[], help='ROS params file (repeatable, later wins)')
    ap.add_argument('--cycles', type=float, default=None, help='maneuver cycles to run (default 8)')
    ap.add_argument('--duration', type=float, default=None, help='seconds to run (instead of --cycles)')
    ap.add_argument('--set', action='append', default=[], help='controller parameter override key=value')
    ap.add_argument('--plant-set', action='append', default=[], help='plant parameter override key=value')
    ap.add_argument('--sweep', action='append', default=[],
                    help='controller key=v1,v2,... or key=v1;v2 for list values (grid over all)')
    ap.add_argument('--warm', help='estimates YAML to start from (sets estimates_file)')
    ap.add_argument('--out', help='directory for steps.csv, summary.json, estimates.yaml')
    ap.add_argument('--summarize', metavar='RUN', help='only summarize a recorded run from its bag (run directory, '
                    'bag directory or .mcap file; = ros2 run wdm_bags summary RUN)')
    ap.add_argument('--markdown', action='store_true', help='print the per-cycle table as Markdown')
    robustness.add_arguments(ap)
    args = ap.parse_args(argv)
    try:
        if args.robustness:
            return robustness.main_matrix(args, _parse_sets(args.set))
        if args.summarize:
            return summarize_run(args.summarize, args.markdown)
        files = experiment_files(args.experiment) if args.experiment else []
        files += [find_config(p) for p in args.params]
        if not files:
            raise ConfigError('experiment', 'give --experiment NAME or --params FILE')
        plant_values = batch.merged_params(files, 'plant_sim', _parse_sets(args.plant_set))
        ctl_values = batch.merged_params(files, 'adaptive_controller', _parse_sets(args.set))
        if args.warm:
            ctl_values['estimates_file'] = args.warm
        cycles = args.cycles if args.cycles is not None or args.duration is not None else 8.0
        grid = []
        for item in args.sweep:
            if '=' not in item:
                raise ConfigError('sweep', f'expected key=v1,v2,..., got {item!r}')
            key, values = item.split('=', 1)
            sep = ';' if ';' in values else ','
            grid.append([(key, _parse_sets([f'{key}={v}'])[key]) for v in values.split(sep)])
        name = args.experiment or ' + '.join(args.params)
        for combo in itertools.product(*grid) if grid else [()]:
            values = {**ctl_values, **dict(combo)}
            result = batch.run(plant_values, values, duration=args.duration, cycles=cycles, keep_rows=bool(args.out))
            label = name + (' [' + ', '.join(f'{k}={v}' for k, v in combo) + ']' if combo else '')
            print((batch.format_markdown if args.markdown else batch.format_summary)(label, result), flush=True)
            if args.out and not grid:
                os.makedirs(args.out, exist_ok=True)
                batch.write_csv(os.path.join(args.out, 'steps.csv'), result.rows, result.basis)
                with open(os.path.join(args.out, 'summary.json'), 'w', encoding='utf-8') as fh:
                    json.dump({'name': name, 'files': files, **batch.summary_dict(result)}, fh, indent=1)
                save_estimates_yaml(os.path.join(args.out, 'estimates.yaml'), result.estimates)
                print(f'wrote {args.out}/steps.csv, summary.json, estimates.yaml')
    except ConfigError as exc:
        print(f'wdm_batch: {exc}', file=sys.stderr)
        return 2
    return 0


if __name__ == '__main__':
    sys.exit(main())
