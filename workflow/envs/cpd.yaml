# Software of every rule when run with `--software-deployment-method conda`
# (e.g. on a cluster without the repo's .venv): Python 3.11 and this package
# with its pinned dependencies from pyproject.toml.
channels:
  - conda-forge
  - nodefaults
dependencies:
  - python=3.11
  - pip
  - pip:
      - --editable ../..
