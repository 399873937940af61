"""The ``kinteach`` command line: one thin click layer over the library.

Each command lives in its own module and is imported only when it runs, so ``kinteach --help``
stays fast (no numpy, MuJoCo or Pinocchio at start-up).
"""
