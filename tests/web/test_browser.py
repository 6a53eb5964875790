"""The browser the tablet and report tests use starts and renders a page (so that a missing
Chromium is one clear failure, not a cascade)."""


def test_chromium_renders_and_clicks(page):
    page.set_content("<button data-code='H1' onclick=\"this.dataset.done='yes'\">place</button>")
    page.click("[data-code=H1]")
    assert page.get_attribute("[data-code=H1]", "data-done") == "yes"
