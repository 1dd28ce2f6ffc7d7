# Optional: `pip install pre-commit && pre-commit install` runs `make lint`'s checks on each
# commit. Local hooks with the project venv's tools (make venv): nothing is downloaded, and the
# versions are those pinned in constraints.txt.
repos:
  - repo: local
    hooks:
      - id: ruff-check
        name: ruff check
        entry: .venv/bin/ruff check --force-exclude
        language: system
        types: [python]
      - id: mypy
        name: mypy (orchestration/, components/)
        entry: .venv/bin/mypy
        language: system
        types: [python]
        pass_filenames: false
