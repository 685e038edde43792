# The documentation site. Build it with `python -m tdcsym.docs --out DIR` (it executes the notebooks, generates the
# CLI, API and equation pages into a scratch copy of docs/, then runs mkdocs in strict mode); `mkdocs build` alone
# lacks the generated pages.
site_name: tdcsym
site_description: Symbolic derivation and verification of time-delayed control and disturbance observers for robot
  manipulators in Cartesian space
docs_dir: docs
strict: true
theme:
  name: material
  font: false  # the system's fonts: the site loads nothing from outside
  features:
    - navigation.sections
    - navigation.top
    - navigation.indexes
    - content.code.copy
    - search.highlight
  palette:
    primary: indigo
markdown_extensions:
  admonition: {}
  attr_list: {}
  tables: {}
  toc:
    permalink: true
  pymdownx.arithmatex:
    generic: true
  pymdownx.highlight: {}
  pymdownx.superfences: {}
  pymdownx.details: {}
  tdcsym.docs.mathstar: {}  # D*, H*, α* in prose stay stars, not emphasis
plugins:
  search: {}
  autorefs: {}
  mkdocstrings:
    handlers:
      python:
        options:
          docstring_style: google
          # an Args entry naming no parameter fails the build; a type is read from the signature where it has one
          docstring_options:
            warn_unknown_params: true
            warn_missing_types: false
          show_source: false
          members_order: source
          show_root_heading: true
          show_signature_annotations: true
          separate_signature: true
          filters: ["!^_"]
          show_submodules: false
          merge_init_into_class: true
extra_javascript:
  - assets/mathjax-config.js
  - assets/mathjax/MathJax.js?config=TeX-AMS-MML_HTMLorMML-full
extra_css:
  - assets/extra.css
nav:
  - Getting started: index.md
  - The paper's chain: paper-chain.md
  - The paper's equations: equations.md
  - Your robot: your-robot.md
  - Your derivation: your-derivation.md
  - Where TDC goes unstable: where-tdc-goes-unstable.md
  - Disturbances, noise and delay: disturbances.md
  - An independent plant (MuJoCo): mujoco.md
  - Performance: performance.md
  - Command line: cli.md
