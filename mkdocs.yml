# Documentation site of gearjax: `make docs` builds it into out/site (python -m mkdocs build --strict).
site_name: gearjax
site_description: A differentiable JAX simulator of planetary gear dynamics
docs_dir: docs
site_dir: out/site
theme:
  name: mkdocs
  navigation_depth: 3
strict: true
hooks:
  - docs/_hooks.py
exclude_docs: |
  _hooks.py
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
nav:
  - Home: index.md
  - The model: model.md
  - Gearbox files: config.md
  - Notebooks: notebooks.md
  - API reference: api.md
  - References: references.md
markdown_extensions:
  - toc:
      permalink: true
  - admonition
  - tables
  - pymdownx.superfences
plugins:
  - search
  - autorefs
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            # The docstrings use reST-style roles and free-form "**Arguments:**" paragraphs,
            # not a parsed docstring style: render them as written.
            docstring_style: null
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            show_signature_annotations: false
            separate_signature: true
            members_order: source
            filters: ["!^_"]
            heading_level: 2
