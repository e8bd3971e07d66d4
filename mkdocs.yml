# The documentation site: `mkdocs build --strict` (the `docs` extra: pip install ".[docs]").
site_name: dcji-pin
site_description: Motion planning of non-holonomic robots with Jacobian inverses in the endogenous configuration space, on Pinocchio.
docs_dir: docs
site_dir: site

theme:
  name: material
  features:
    - content.code.copy
    - navigation.sections
    - toc.follow

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Model files: model-files.md
  - The shipped robots: shipped-robots.md
  - Your own robot: robots.md
  - Reproducing the paper: paper.md
  - Certified end point: certified.md
  - Robustness: robustness.md
  - Constraints: constraints.md
  - Cluttered scenes: global.md
  - Minimum-energy plans: optimization.md
  - Dynamics: dynamics.md
  - Viewer: viewer.md
  - Sweeps: sweep.md
  - Design: design.md
  - Performance: performance.md
  - The compiled rollout: kernel.md
  - "Performance: the compiled rollout": kernel-performance.md
  - Development: development.md
  - API:
      - api/index.md
      - Model files and robots: api/model.md
      - The control system: api/system.md
      - Planning: api/planning.md
      - Constraints and objectives: api/constraints.md
      - Results, plots, viewer: api/results.md
      - Sweeps: api/sweep.md
      - Errors: api/errors.md
      - References: api/reference.md

validation:
  nav:
    omitted_files: warn
    not_found: warn
  links:
    not_found: warn
    anchors: warn
    absolute_links: warn
    unrecognized_links: warn

markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.highlight
  - pymdownx.inlinehilite

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: google
            docstring_options:
              # Docstrings give shapes and units in prose (`J: (r, s)`), not types, and
              # their sections are not linted; --strict still fails on a broken link, a
              # missing page, or a `::: name` that does not exist.
              warnings: false
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            show_symbol_type_heading: true
            members_order: source
            filters: ["!^_"]
            heading_level: 2
            merge_init_into_class: true
            show_signature_annotations: false
