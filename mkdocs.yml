site_name: nnstab-sym
site_description: Symbolic design and verification of NN computed-torque controllers for nonholonomic mobile robots
repo_url: ""
strict: true
theme:
  name: material
  features: [navigation.sections, content.code.copy]
nav:                          # by purpose: learn by doing, do a task, look up, understand
  - Home: index.md
  - Tutorials:
      - Your own platform: stories/own-platform.md
      - A car-like robot from a file: stories/car-like.md
      - Your own plant: stories/own-plant.md
      - Your own claim: stories/own-claim.md
      - Your own controller in C: stories/own-controller-c.md
  - How-to:
      - Run each command: guide.md
  - Reference:
      - Command line: cli.md
      - File formats: file-formats.md
      - Python API: python-api.md
      - C API: c-api.md
      - Glossary of symbols: glossary.md
  - Explanation:
      - What it finds: findings.md
      - How the audit decides: verdicts.md
extra_javascript:
  - https://cdn.jsdelivr.net/npm/mathjax@3/es5/tex-mml-chtml.js
hooks:
  - docs/hooks.py
exclude_docs: |               # the build hook lives beside the pages but is not one
  hooks.py
markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences
  - pymdownx.arithmatex:      # the derivation reports' $$ … $$ and $ … $, rendered by MathJax
      generic: true
  - pymdownx.snippets:
      base_path: ["."]
      check_paths: true
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: ["."]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            members_order: source
            heading_level: 3
            filters: ["!^_"]
