# The documentation site: `python -m pip install -e ".[docs]"`, then `mkdocs serve` (live preview
# at http://127.0.0.1:8000) or `mkdocs build --strict` (into site/; CI: tests/test_docs_build.py).
site_name: predef-env
site_description: Predefined-time tracking control of a quantized electromechanical system, as a Gymnasium benchmark.
docs_dir: docs
site_dir: site
strict: true
exclude_docs: |
  hooks/
  figures/**/*.json

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.suggest

hooks:
  - docs/hooks/cli_page.py
  - docs/hooks/repo_files.py

validation:
  nav:
    omitted_files: warn
    not_found: warn
  links:
    not_found: warn
    anchors: warn
    absolute_links: info
    unrecognized_links: warn

markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.details
  - pymdownx.highlight
  - pymdownx.arithmatex:
      generic: true

plugins:
  - search
  - autorefs
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: google
            # the signatures carry the types; a Returns section is one description
            docstring_options:
              warn_missing_types: false
              returns_multiple_items: false
            docstring_section_style: table
            show_source: false
            show_root_heading: true
            show_root_full_path: false
            show_symbol_type_heading: true
            members_order: source
            merge_init_into_class: true
            separate_signature: true
            show_signature_annotations: true
            signature_crossrefs: true
            filters: ["!^_"]
            extensions:
              - docs/hooks/griffe_roles.py:SphinxRoles

nav:
  - Home: index.md
  - User guide:
      - Getting started: getting-started.md
      - The environment: environment.md
      - Tasks and the normalised score: tasks.md
      - Controllers: controllers.md
      - Prescribed-time control: prescribed_time.md
      - Model predictive control: mpc.md
      - Learning: learning.md
      - Trained policies: policies.md
      - "Reliability: what a fault costs": reliability.md
      - Command line: cli.md
  - Results:
      - Does the paper reproduce?: results/paper.md
      - Is T_j a settling-time setting?: results/tj.md
      - Learned against analytic: results/learned.md
      - Speed: results/speed.md
  - Reference:
      - predef_env: api/predef_env.md
      - agents: api/agents.md
      - Config dataclasses: api/configs.md
  - Contributing: contributing.md
  - Appendix:
      - The model and the paper's readings: MODEL.md
      - Reproduction in detail: REPRODUCTION.md
      - Analytic results in detail: RESULTS.md
      - Performance in detail: PERFORMANCE.md
      - Leaderboard: LEADERBOARD.md
      - The learning campaign: RL_RESULTS.md
