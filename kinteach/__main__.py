"""``python -m kinteach``: the console script's entry (``kinteach.cli.entry``), with an interrupt
that lands while that small module itself imports ending in one line and 130, as later ones do."""

try:
    from kinteach.cli.entry import main
except KeyboardInterrupt:  # Ctrl-C before the handlers (SIGTERM then still kills: 143)
    import sys

    sys.stderr.write("kinteach: interrupted\n")
    sys.exit(130)

main()
