# The manual of mixteam: a MkDocs site with the Material theme (make site: mkdocs build --strict).
# The pages under docs/reference/ are generated (python -m deploy.docs_pages, make docs); tests/test_docs.py
# checks that they are fresh and that the site builds strictly (a broken link or a page left out fails it).
site_name: mixteam
site_description: Mixed human-robot teams, each member its own process and Zenoh peer
docs_dir: docs
site_dir: site
strict: true

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - navigation.footer
    - toc.follow
    - search.highlight
    - content.code.copy
  palette:
    - scheme: default
      toggle: {icon: material/brightness-7, name: Dark mode}
    - scheme: slate
      toggle: {icon: material/brightness-4, name: Light mode}

markdown_extensions:
  - tables
  - admonition
  - attr_list
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences
  - pymdownx.details

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Team files: team-files.md
  - The teams of the papers:
      - The kitting team (000): teams/kitting.md
      - The fetch/build team (001, 003): teams/fetchbuild.md
      - The pilot team (004): teams/pilot.md
  - Time and the clock: time.md
  - The tablet and devices: tablet.md
  - A study with people: lab-study.md
  - Security: security.md
  - Faults and the audit: faults.md
  - Studies:
      - Studies: studies/index.md
      - On a Dask cluster: studies/cluster.md
      - Parameter sweeps: studies/sweeps.md
  - Reports and the live view: reports.md
  - The 3D view: view3d.md
  - The scheduling engine: engine.md
  - The recording: recording.md
  - Layout: layout.md
  - The papers: references.md
  - Reference:
      - The mixteam command: reference/cli.md
      - The protocol: reference/protocol.md
      - The parameter table: reference/parameters.md
