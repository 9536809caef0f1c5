site_name: semiflex_pin
site_description: Semi-flexible robot links for Pinocchio
docs_dir: docs
strict: true
exclude_docs: |
  *.py
  data/

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

theme:
  name: material
  font: false  # no Google fonts: the site builds and reads offline
  features:
    - navigation.sections
    - content.code.copy

hooks:
  - docs/hooks.py

markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.details

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: google
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            members_order: source
            show_signature_annotations: true
            separate_signature: true
            filters: ["!^_"]
            heading_level: 2

nav:
  - Getting started: index.md
  - Concepts: concepts.md
  - The paper's experiment: paper.md
  - Errata in the paper: errata.md
  - Compensating IK: ik.md
  - Loads and joints: loads.md
  - Calibrating a real arm: calibration.md
  - Batches and maps: batches.md
  - Threads, processes and clusters: parallel.md
  - "Dynamics: vibration and simulation": dynamics.md
  - Visualisation: visualisation.md
  - Your own robot: robot.md
  - The model in other tools: pinocchio.md
  - Performance: performance.md
  - CLI reference: cli.md
  - Examples: examples.md
  - Contributing: contributing.md
  - API reference:
      - api/index.md
      - FlexibleArm: api/arm.md
      - Core model: api/core.md
      - URDF: api/urdf.md
      - Kinematics: api/kinematics.md
      - Deflection models: api/deflection.md
      - Inverse kinematics: api/ik.md
      - Error maps: api/workspace.md
      - Identification: api/identification.md
      - "Dynamics API: semiflex_pin.dynamics": api/dynamics.md
      - The paper: api/paper.md
      - Viewer: api/viz.md
      - Arm specs: api/spec.md
      - Benchmark: api/bench.md
      - Validation, files, threads, exceptions: api/support.md
