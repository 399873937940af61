# The checks .ci/run runs, before each commit: `pip install pre-commit && pre-commit install`.
# The versions are those of pyproject.toml's lint extra.
repos:
  - repo: local
    hooks:
      - id: ruff-check
        name: ruff check
        entry: ruff check
        language: python
        additional_dependencies: ["ruff==0.17.8"]
        types_or: [python, pyi]
      - id: ruff-format
        name: ruff format --check
        entry: ruff format --check
        language: python
        additional_dependencies: ["ruff==0.17.8"]
        types_or: [python, pyi]
      - id: basedpyright
        name: basedpyright (basic)
        entry: basedpyright
        language: python
        additional_dependencies: ["basedpyright==1.40.2"]
        pass_filenames: false
        types: [python]
