"""Sub-commands of the `gail-footstep` command line, one module each (add_arguments, run)."""
