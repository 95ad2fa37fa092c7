"""campaign: run a campaign file on Dask, then analyse it (scripts/campaign.sh; docs/campaigns.md).

Options: dps_studies.campaign_args. Bad input: one line on stderr, exit code 2; a failing
task: one line naming it, exit 1 (the finished rows stay); SIGINT or SIGTERM: one line naming
the runs kept, exit 130 (the same command resumes). DIR/run.yaml records the command, git
commit, dirty flag and package versions of the latest invocation.
"""
import sys
from pathlib import Path

from dps_common import provenance
from dps_common.cli import UsageError, command_line, interrupt_on_signals, repo_dir

from dps_studies import campaign_report
from dps_studies.campaign_args import build_parser
from dps_studies.campaign import NAME, RowStore, run_campaign
from dps_studies.campaign_file import CampaignError, load_campaign
from dps_studies.runner import ClusterError, TaskError


# ---------------------------------------------------------------------------- command line
def main(argv=None):
    """Command line (see the module docstring); exit 2 with one line on bad input."""
    interrupt_on_signals()   # Ctrl-C / kill -INT / kill: also when started in the background
    argv = sys.argv[1:] if argv is None else list(argv)
    out = None
    try:
        args = build_parser().parse_args(argv)
        if not args.workers.isdigit() or int(args.workers) < 1:
            raise UsageError(f"--workers '{args.workers}': must be an integer >= 1")
        if args.serial and args.scheduler:
            raise UsageError("--serial and --scheduler exclude each other")
        campaign = load_campaign(args.file)
        out = Path(args.out) if args.out else \
            repo_dir() / "runs" / f"campaign_{Path(args.file).stem}"
        if out.exists() and not out.is_dir():
            raise UsageError(f"--out '{out}' is not a directory")
        out.mkdir(parents=True, exist_ok=True)
        command = command_line("scripts/campaign.sh", argv)
        provenance.write_record(out, command)
        total, computed = run_campaign(campaign, out, int(args.workers), args.scheduler,
                                       args.serial, command)
        print(f"{NAME}: {total} runs in {out / 'rows'} ({computed} computed now)", flush=True)
        if not args.no_analysis:
            campaign_report.write_report(out, campaign)
    except (UsageError, CampaignError, ClusterError) as exc:
        print(f"{NAME}: {exc}", file=sys.stderr)
        return 2
    except TaskError as exc:
        print(f"{NAME}: {exc}; the rows finished so far are kept (run again to resume)",
              file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        kept = len(RowStore(out).read()) if out is not None and (out / "rows").is_dir() else 0
        print(f"{NAME}: interrupted; the {kept} finished run(s) are kept in {out} (the same "
              f"command resumes)", file=sys.stderr)
        return 130
    return 0



if __name__ == "__main__":
    raise SystemExit(main())
