import sys

from companion.pipeline import session

if __name__ == "__main__":   # not when a spawned child process imports this module
    session.start()   # before the command line imports NumPy and PyTorch: the pins apply to them
    from companion.cli.commands import main

    sys.exit(main())
