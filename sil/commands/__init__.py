"""One module per `tractor-sil` subcommand; each exposes `register(subparsers)`."""
