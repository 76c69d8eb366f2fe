# Conda route for course users:  conda env create -f environment.yml
#                                conda activate liegeo && jupyter lab notebooks/
# The same packages as pyproject.toml's core dependencies plus its "notebooks"
# extra, from conda-forge (the pip route, `make lab`, pins exact versions in
# requirements.lock instead). liegeo itself is installed from this folder.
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
  - pyvista>=0.44
  - pydicom>=3.0
  - pillow>=10
  - nibabel>=5
  - nilearn>=0.10
  - tqdm>=4.66
  - numba>=0.60
  - joblib>=1.3
  # notebooks
  - jupyterlab>=4
  - ipykernel>=6
  - ipympl>=0.9
  - trame>=3
  - trame-vtk>=2.8
  - trame-vuetify>=2.7
  - pip
  - pip:
      # pyvista's interactive trame backend (views3d.show) lives here since 0.49
      - trame-pyvista[jupyter]
      - -e .
