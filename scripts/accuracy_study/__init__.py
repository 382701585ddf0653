"""The accuracy study: what accuracy costs in time (a benchmark, not a test), run by
scripts/accuracy. Its runs, the measurement against a reference and the plans (which runs the
default, --quick, --tiny and --large versions make) are hycloth.accuracy
(python/hycloth/accuracy.py); here:

    study.py     the three studies (sweep, fig2, orders), the CSV, the command line
    report.py    docs/accuracy.md and its plots from the rows
    tables.py    row selection and the Markdown tables
    verdicts.py  the verdicts, worded by the numbers they quote
    plots.py     the plots (matplotlib, Agg)

Run as `build/venv/bin/python scripts/accuracy_study [flags]`, or with scripts/ on the path
`build/venv/bin/python -m accuracy_study [flags]`."""
