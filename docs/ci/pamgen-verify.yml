# GitHub Actions job for the repository your generated C is committed to: `pamgen verify` on
# every push (docs/verification.md). Copy it to .github/workflows/pamgen-verify.yml.
#
# pamgen is not published on a package index: install it from your pamgen repository, at the
# revision that generated the C (MANIFEST.json's "versions"), either
#   - as a wheel built there (`python -m pip wheel --no-deps . -w dist`) and committed here or
#     fetched as a CI artifact: PAMGEN: tools/pamgen-0.1.0-py3-none-any.whl
#   - or from a pinned revision: PAMGEN: "pamgen @ git+https://git.example.com/you/pamgen@<commit>"
# with that revision's constraints.txt (the exact versions it was tested and generated with).
name: pamgen-verify
on: [push, pull_request]
jobs:
  pamgen-verify:
    runs-on: ubuntu-latest
    env:
      PAMGEN: tools/pamgen-0.1.0-py3-none-any.whl
      PAMGEN_CONSTRAINTS: tools/pamgen-constraints.txt
    steps:
      - uses: actions/checkout@v4
      - uses: actions/setup-python@v5
        with: {python-version: "3.11"}
      - name: install pamgen
        run: python -m pip install -c "$PAMGEN_CONSTRAINTS" "$PAMGEN"
      - name: pamgen verify
        # add --static for cppcheck's MISRA C:2012 check (install "$PAMGEN[misra]" above)
        run: pamgen verify --generated generated --params rig.toml --junit verify.xml
      - uses: actions/upload-artifact@v4
        if: always()
        with: {name: pamgen-verify, path: verify.xml}
