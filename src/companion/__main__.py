import sys

from companion.book.cli import main

sys.exit(main())
