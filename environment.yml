# conda / mamba environment for students on Windows or conda:
#   conda env create -f environment.yml && conda activate mcsensors
#   python -m mcsensors.lab                     (from the repository root: the same student
#                                               configuration and workspace as `make lab`)
# Same packages and lower bounds as pyproject.toml's [project] dependencies
# (tests/test_environment.py checks it). opencv-python-headless comes from PyPI,
# as on every other platform, so all students run the same OpenCV build.
name: mcsensors
channels:
  - conda-forge
dependencies:
  - python=3.11
  - pip
  - numpy>=1.26
  - scipy>=1.11
  - matplotlib>=3.8
  - ipywidgets>=8.1
  - jupyterlab>=4.2,<5
  - nbgrader>=0.9,<0.10
  - pyulog>=1.0
  - pyserial>=3.5
  - tqdm>=4.66
  - nbclient>=0.10
  - nbformat>=5.10
  - ipykernel>=6.29
  - pip:
      - opencv-python-headless>=4.9
      - georinex>=1.16
      - pygeomag>=1.1
      - pymavlink>=2.4.41
      - -e .
