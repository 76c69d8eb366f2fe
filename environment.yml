# Conda route for course users:  conda env create -f environment.yml
#                                conda activate liegeo && jupyter lab notebooks/
# The same packages as pyproject.toml's core dependencies plus its "notebooks"
# extra, with the same lower bounds, from conda-forge (the pip route, `make lab`,
# installs the exact versions of requirements-lab.lock instead). The trame
# packages come through pip, pinned to the lock: trame-pyvista (not on
# conda-forge) pins trame and its parts to narrow ranges, and pip would
# otherwise replace conda's copies. Every conda package a pip package needs
# carries that pip package's bounds here (pyvista>=0.48), so pip replaces none.
# liegeo itself is installed from this folder. tests/test_environment_files.py
# checks all of this against pyproject.toml and requirements.lock.
name: liegeo
channels:
  - conda-forge
dependencies:
  - python=3.11
  # core
  - numpy>=1.26
  - scipy>=1.11
  - matplotlib>=3.8
  - ipywidgets>=8
  - pyvista>=0.48
  - pydicom>=3.0
  - pillow>=10
  - nibabel>=5
  - nilearn>=0.10
  - tqdm>=4.66
  - numba>=0.60
  - joblib>=1.4
  # notebooks
  - jupyterlab>=4
  - ipykernel>=6
  - ipympl>=0.9
  - jupyter-server-proxy>=4
  - pip
  - pip:
      # pyvista's interactive trame backend (views3d.show), pinned as in the lock
      - trame==4.0.0
      - trame-vtk==2.11.17
      - trame-vuetify==3.3.0
      - trame-pyvista[jupyter]==0.3.6
      - -e .
