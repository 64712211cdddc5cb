site_name: vrheo
site_description: "A virtual rheometer: SDPD with arbitrary-flow boundary conditions"
docs_dir: docs
site_dir: site
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
nav:
  - Getting started: index.md
  - The method: theory.md
  - Experiment-file keys: keys.md
  - Time-dependent protocols: protocols.md
  - Coupling to continuum solvers: coupling.md
  - Examples: examples.md
  - Python API: api.md
  - The paper, figure by figure: paper.md
  - Validation: validation.md
  - Performance: performance.md
markdown_extensions:
  - tables
  - admonition
  - toc:
      permalink: true
  - pymdownx.arithmatex:
      generic: true
  - pymdownx.superfences
extra_javascript:
  - javascripts/mathjax.js
  - https://cdn.jsdelivr.net/npm/mathjax@3/es5/tex-mml-chtml.js
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: google
            docstring_options:
              warn_unknown_params: false
              warn_missing_types: false
            show_source: false
            show_root_heading: true
            members_order: source
            filters: ["!^_"]
