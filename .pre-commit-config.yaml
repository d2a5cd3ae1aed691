# pre-commit install  — runs the same ruff lint and format checks as `make lint` on each commit
repos:
  - repo: https://github.com/astral-sh/ruff-pre-commit
    rev: v0.17.7  # the ruff of constraints.txt
    hooks:
      - id: ruff
        args: [--fix]
      - id: ruff-format
