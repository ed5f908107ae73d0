"""The two message catalogues (static/i18n/en.json, zh.json): the same keys, the same
placeholders, and every key the pages use present in both, so that a string missing from
one language fails here before a browser ever shows it."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

STATIC = Path(__file__).resolve().parents[2] / "static"
LANGS = ("en", "zh")


def catalogue(lang: str) -> dict[str, str]:
    return json.loads((STATIC / "i18n" / f"{lang}.json").read_text(encoding="utf-8"))


# t("key") and tr("key") (the mechanism page's alias), also inside a ternary t(c ? "a" : "b")
CALL = re.compile(r"\b(?:t|tr)\(\s*\"([^\"]+)\"")
TERNARY = re.compile(r"\b(?:t|tr)\([^()\"]*\?\s*\"([^\"]+)\"\s*:\s*\"([^\"]+)\"")
# t(`prefix.${...}`): the prefix must name at least one key
TEMPLATE = re.compile(r"\b(?:t|tr)\(`([\w.-]*)\$\{")
HTML_KEY = re.compile(r"data-i18n(?:-[a-z-]+)?=\"([^\"]+)\"")
PLACEHOLDER = re.compile(r"\{(\w+)\}")


def used_keys() -> tuple[set[str], set[str]]:
    keys, prefixes = set(), set()
    for js in (STATIC / "js").rglob("*.js"):
        text = js.read_text(encoding="utf-8")
        keys |= set(CALL.findall(text))
        for a, b in TERNARY.findall(text):
            keys |= {a, b}
        prefixes |= {p for p in TEMPLATE.findall(text) if p}
    for html in STATIC.glob("*.html"):
        keys |= set(HTML_KEY.findall(html.read_text(encoding="utf-8")))
    return keys, prefixes


def test_the_two_catalogues_hold_the_same_keys():
    en, zh = catalogue("en"), catalogue("zh")
    assert sorted(set(en) - set(zh)) == []
    assert sorted(set(zh) - set(en)) == []
    assert len(en) > 300


@pytest.mark.parametrize("lang", LANGS)
def test_no_message_is_empty(lang):
    assert [k for k, v in catalogue(lang).items() if not v.strip()] == []


def test_each_message_has_the_same_placeholders_in_both_languages():
    en, zh = catalogue("en"), catalogue("zh")
    differ = {k: (sorted(set(PLACEHOLDER.findall(en[k]))), sorted(set(PLACEHOLDER.findall(zh[k]))))
              for k in en if set(PLACEHOLDER.findall(en[k])) != set(PLACEHOLDER.findall(zh.get(k, "")))}
    assert differ == {}


@pytest.mark.parametrize("lang", LANGS)
def test_every_key_the_pages_use_is_in_the_catalogue(lang):
    keys, prefixes = used_keys()
    assert len(keys) > 200  # the grep found the pages' calls
    cat = catalogue(lang)
    assert sorted(k for k in keys if k not in cat) == []
    assert sorted(p for p in prefixes if not any(k.startswith(p) for k in cat)) == []


def test_the_chinese_catalogue_is_chinese_and_uses_the_clinical_words():
    zh = catalogue("zh")
    han = re.compile(r"[\u4e00-\u9fff]")
    # every message with English words in the English catalogue has Chinese characters
    en = catalogue("en")
    wordy = [k for k, v in en.items() if re.search(r"[A-Za-z]{3,}", PLACEHOLDER.sub("", v))]
    untranslated = [k for k in wordy if not han.search(zh[k]) and not k.endswith(".tech") and k != "plot.t"]
    assert untranslated == []
    words = " ".join(zh.values())
    for term in ("髋关节", "膝关节", "踝关节", "关节活动度", "患者", "工作空间", "轨迹", "停止", "暂停"):
        assert term in words, term


def test_a_missing_key_would_be_found_by_the_grep(tmp_path):
    # the check above is only as good as the grep: it must see each form of call
    text = 't("a.b") tr("c.d", { x }) t(ok ? "e.f" : "g.h") t(`check.${name}`)'
    assert set(CALL.findall(text)) == {"a.b", "c.d"}
    assert TERNARY.findall(text) == [("e.f", "g.h")]
    assert TEMPLATE.findall(text) == ["check."]
    assert HTML_KEY.findall('<b data-i18n="x.y" data-i18n-aria-label="z.w">') == ["x.y", "z.w"]
