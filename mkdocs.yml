site_name: rds-gym
site_description: >-
  Reshaped Dynamical Systems (Saveriano & Lee, IROS 2018) on Gymnasium/PyBullet arm environments,
  and a benchmark against reinforcement-learning baselines.
repo_name: rds-gym
docs_dir: docs
strict: true

theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
    - search.highlight

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Glossary: glossary.md
  - Environments: environments.md
  - Agents: agents.md
  - Benchmark: benchmark.md
  - Score your own agent: score-your-agent.md
  - Teaching: teach.md
  - The paper's experiments: paper.md
  - Architecture: architecture.md
  - API reference: api.md

# docs/results is a link to the repository's results/ folder: pages link to its figures and
# Markdown reports, and pymdownx.snippets includes the reports' text as the bench wrote it.
# docs/hooks/include_section.py puts sections of the committed reports (results/**/summary.md) into
# pages, as the code wrote them: `<!-- include-section: PATH "HEADING" -->`.
hooks:
  - docs/hooks/include_section.py

exclude_docs: |
  hooks/
  results/**/*.csv
  results/**/runs/
  results/**/models/
  results/**/*.db
  results/**/*.sqlite*
  results/**/*.npz
  results/**/*.json

validation:
  nav:
    omitted_files: info
    not_found: warn
  links:
    not_found: warn
    anchors: warn
    absolute_links: warn
    unrecognized_links: warn

markdown_extensions:
  - admonition
  - def_list
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.arithmatex
  - pymdownx.superfences
  - pymdownx.highlight
  - pymdownx.snippets:
      base_path: ["."]
      check_paths: true

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: ["."]
          options:
            docstring_style: sphinx
            show_source: false
            show_root_heading: true
            show_signature_annotations: true
            separate_signature: true
            members_order: source
            merge_init_into_class: true
            filters: ["!^_"]
