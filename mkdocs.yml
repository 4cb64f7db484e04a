# The documentation site: `pip install -e '.[docs]'`, then `mkdocs serve`
# (or `mkdocs build`; CI builds it with --strict, warnings as errors).
site_name: gpdsl
site_description: A typed genetic-programming language and compiler for evolving physics-based creature animations
docs_dir: docs
# docs/hooks holds build code, not pages.
exclude_docs: |
  hooks/
site_dir: site
strict: true

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight
  palette:
    - scheme: default
      toggle: {icon: material/weather-night, name: Dark}
    - scheme: slate
      toggle: {icon: material/weather-sunny, name: Light}

nav:
  - Home: index.md
  - Tutorial: tutorial.md
  - Guide:
      - The language: language.md
      - Command line: cli.md
      - Python API: python.md
      - The physical world: world.md
      - Evolution: evolution.md
      - Seeing and comparing: seeing.md
      - Editors: editors.md
      - Notebooks: notebooks.md
  - Experiments:
      - Running experiments: running-experiments.md
      - Experiments and results: experiments.md
  - Reference:
      - Python API reference: api.md
      - Numeric semantics: semantics.md
      - Benchmarks: benchmarks.md
      - Design: design.md

# Every link and anchor between pages is checked; with strict, a broken one
# fails the build.
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

markdown_extensions:
  - tables
  - admonition
  - toc:
      permalink: true
  # Code blocks are coloured by Pygments, so ```gp blocks get gpdsl's own
  # lexer (found through its entry point, as pygmentize finds it).
  - pymdownx.highlight:
      use_pygments: true
  - pymdownx.superfences

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            extensions:
              - docs/hooks/griffe_roles.py
            docstring_style: sphinx
            show_root_heading: true
            show_source: false
            members_order: source
            heading_level: 3
            show_signature_annotations: true
            separate_signature: true
