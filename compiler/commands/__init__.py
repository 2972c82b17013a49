"""The sub-commands of `mplan`, one module per command; `compiler/cli.py` registers each.

`common.py` holds what they share (exit codes, the error printer, the input-file check,
compiling a file for `compile` and `run`); `lint_cmd.py`, `compile_cmd.py`, `run_cmd.py` and
`backproject_cmd.py` are the commands (`render` lives beside its pictures, `render/cli.py`).
Argument parsing, printing and exit codes only: the stages they call never print.
"""
