site_name: ornithopter-ocp
site_description: "Flapping-wing flight dynamics: strip aerodynamics, multi-body dynamics, periodic trim by collocation, Floquet modes, periodic LQR, design studies"
docs_dir: docs
exclude_docs: |
  hooks/
hooks:
  - docs/hooks/reference.py  # the API, vehicle-file and command-line references and the examples page
theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Concepts: concepts.md
  - How-to guides:
      - A new vehicle file: how-to/vehicle-file.md
      - A measured polar: how-to/polar.md
      - A design study on a Dask cluster: how-to/dask.md
      - A turn: how-to/turn.md
      - Predictive control: how-to/predictive.md
      - A bifurcation diagram: how-to/bifurcation.md
  - Examples: examples.md
  - The model:
      - The model as built: model.md
      - Control and design: control_and_design.md
  - Architecture: architecture.md
  - Reference:
      - API (oo.): reference/api.md
      - Vehicle file: reference/vehicle-file.md
      - Command line: reference/cli.md
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: numpy
            show_root_heading: true
            show_root_full_path: false
            show_source: false
            show_signature_annotations: false
            separate_signature: true
            members_order: source
            filters: ["!^_"]
            merge_init_into_class: true
markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.details
  - pymdownx.highlight
  - pymdownx.superfences
  - pymdownx.snippets:
      base_path: ["."]
      check_paths: true
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
