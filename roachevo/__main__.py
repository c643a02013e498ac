"""``python -m roachevo`` entry point."""

from roachevo.cli.app import main

main()
