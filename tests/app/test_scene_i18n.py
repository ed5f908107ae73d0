"""The leg's 3D view speaks the page's language (issue 14 item 8): every text of its viser GUI
panel (the panel's title, the folders, the button, the checkbox, their hints, the legend)
is a message of the pages' catalogue (static/i18n/<lang>.json, keys scene3d.*) in the
language the console page asks for (GET /viewer/?lang=), as the ankle's 3D view does.

The panel is one for every viewer of the server (viser's GUI is the server's): the last
page to open the view sets its language, and a viewer already connected gets the panel
rebuilt in it."""

from __future__ import annotations

import asyncio
import re

import httpx
import pytest

from app.convert import leg_from_rest
from app.i18n import catalogue, text
from app.viewer.leg import OrthosisScene, legend_md
from robot.devices import get_device
from tests.app.test_ankle_viewer import _gui_bytes
from tests.app.test_viewer import viewer_server  # noqa: F401 (the fixture)
from tests.conftest import free_port

PANEL_KEYS = ("scene3d.view", "scene3d.side", "scene3d.side.hint", "scene3d.both", "scene3d.both.hint",
              "scene3d.legend")
# the legend's items (scene3d.legend.<item>): a device with lead screws, one with joint motors
ESCM_ITEMS = ("screws", "links", "patient", "lines", "ghost")
MOTOR_ITEMS = ("motors", "patient", "lines", "ghost")


def panel_texts(scene: OrthosisScene) -> list[str]:
    """Every text of every GUI element the scene's server holds (walked from viser's root
    container, so an element added later without a catalogue text is seen too): labels,
    hints, markdown content."""
    gui = scene.server.gui
    out: list[str] = []

    def walk(container) -> None:
        for child in container._children.values():
            for attr in ("label", "hint", "content"):
                v = getattr(child, attr, None)
                if isinstance(v, str) and v:
                    out.append(v)
            if hasattr(child, "_children"):
                walk(child)

    walk(gui._container_handle_from_uuid["root"])
    return out


class Viewer:
    """What viser hands the connect callback (:meth:`app.viewer.base.ViserScene._fit_panel_to`):
    the client's id, the canvas size it was told, and its client-scoped GUI, here the
    server's own (so that :func:`panel_texts` sees the legend folder drawn for it)."""

    def __init__(self, scene, client_id: int, width: int):
        self.client_id = client_id
        self.camera = type("Cam", (), {"image_width": width, "image_height": 480})()
        self.gui = scene.server.gui


def legend_lines(md: str) -> list[str]:
    """The items of a markdown legend ("- ..." lines)."""
    lines = [ln for ln in md.strip().splitlines() if ln.strip()]
    assert all(ln.startswith("- ") for ln in lines), md
    return [ln[2:] for ln in lines]


def test_the_legend_is_said_from_the_catalogue_for_each_kind_of_device():
    escm, motors = get_device("orthosis-2014"), get_device("llr-ro-2018")
    assert escm.actuator_kind == "escm" and motors.actuator_kind != "escm"
    for lang in ("en", "zh"):
        cat = catalogue(lang)
        screws = legend_lines(legend_md(escm, lang))
        joints = legend_lines(legend_md(motors, lang))
        assert screws == [cat[f"scene3d.legend.{k}"] for k in ESCM_ITEMS]
        assert joints == [cat[f"scene3d.legend.{k}"] for k in MOTOR_ITEMS]
        assert legend_md(None, lang) == legend_md(escm, lang)  # no device yet: the orthosis
    assert "**gold rods**" in legend_md(escm, "en") and "**金色杆**" in legend_md(escm, "zh")
    assert "丝杠" not in legend_md(motors, "zh").replace("没有丝杠", "")  # no lead screw drawn, none named
    assert legend_md(escm, "fr") == legend_md(escm, "en")  # not a language: English


def test_every_text_of_the_panel_is_the_catalogues_in_both_languages_and_follows_a_switch():
    sc = OrthosisScene(port=free_port())
    assert sc.lang == "en" and not sc.set_language("en")
    try:
        sc.start()
        sc._fit_panel_to(Viewer(sc, 1, 1200))  # a viewer connects: its legend folder
        for lang in ("en", "zh", "en"):
            sc.set_language(lang)
            cat, other = catalogue(lang), catalogue("zh" if lang == "en" else "en")
            got = panel_texts(sc)
            # exactly the panel's texts, each the catalogue's in this language
            want = [cat[k] for k in PANEL_KEYS] + [sc.legend_md]
            assert sorted(got) == sorted(want), (lang, got)
            assert [f.label for f in sc._gui_folders] == [cat["scene3d.view"]]  # the server's
            assert sc._legends[1].folder.label == cat["scene3d.legend"]        # the viewer's
            side = sc._gui_camera  # the side-view button
            assert (side.label, side.hint) == (cat["scene3d.side"], cat["scene3d.side.hint"])
            assert (sc._gui_both.label, sc._gui_both.hint) == (cat["scene3d.both"], cat["scene3d.both.hint"])
            assert legend_lines(sc._legends[1].markdown.content) == [
                cat[f"scene3d.legend.{k}"] for k in ESCM_ITEMS]
            # nothing of the other language is left over from before the switch
            assert not set(got) & {other[k] for k in PANEL_KEYS}
        # the rebuilt checkbox still drives the view, and shows its state after a switch
        sc.set_bilateral(True)
        sc.set_language("zh")
        assert sc._gui_both.value is True and sc._gui_both.label == "双腿"
        assert sc.rig("left") is not None
        # the device's legend, in the panel's language
        sc.set_leg(leg_from_rest(thigh_mm=420, shank_mm=330, hip_min_deg=10, hip_max_deg=70,
                                 knee_min_deg=-110, knee_max_deg=-10, device="llr-ro-2018"))
        assert legend_lines(sc._legends[1].markdown.content) == [
            text("zh", f"scene3d.legend.{k}") for k in MOTOR_ITEMS]
        assert sorted(panel_texts(sc)) == sorted([text("zh", k) for k in PANEL_KEYS] + [sc.legend_md])
    finally:
        sc.stop()
    # stopped: the language stays, and a restart draws the panel in it
    assert sc.lang == "zh"
    try:
        sc.start()
        assert sc._legends == {}  # the viewers went with the server
        sc._fit_panel_to(Viewer(sc, 2, 1200))
        assert sc._gui_camera.label == "侧视图" and "**灰色支架**" in sc._legends[2].markdown.content
    finally:
        sc.stop()


# the engineering names of seed 000 Fig. 1-4 (points, link names) and of the 2D page
ENGINEERING = re.compile(r"\b[A-F][12]\b|\bcrus\b|\bcrank\b|\blinks?\b|workspace|trajectory"
                         r"|连杆|曲柄|工作空间|轨迹")


def test_the_legend_says_plain_words_and_keeps_each_engineering_name_in_parentheses_after_them():
    # a therapist reads "thigh lead screw", "shank bars"; the engineer still finds A1-B1 and
    # "crus links", but only inside the "(*...*)" hint that follows the plain words
    en, zh = catalogue("en"), catalogue("zh")
    plain = {"screws": ("thigh lead screw", "knee lead screw"),
             "links": ("thigh bars", "shank bars", "foot plate"),
             "motors": ("thigh and shank bars", "motors at the joints"), "lines": ("foot can reach",)}
    plain_zh = {"screws": ("大腿丝杠", "膝部丝杠"), "links": ("大腿杆", "小腿杆", "脚踏板"),
                "motors": ("大腿杆和小腿杆", "电机"), "lines": ("脚能到达的范围",)}
    hints = {"screws": ("A1-B1", "D2-E2"), "links": ("crus links 1-2", "B1-C1-D1"),
             "lines": ("workspace outline",)}
    hints_zh = {"screws": ("A1-B1", "D2-E2"), "links": ("小腿连杆 1-2", "B1-C1-D1"),
                "lines": ("工作空间轮廓",)}
    for cat, words, tech in ((en, plain, hints), (zh, plain_zh, hints_zh)):
        for item in set(ESCM_ITEMS) | set(MOTOR_ITEMS):
            line = cat[f"scene3d.legend.{item}"]
            hint = re.findall(r"[(（]\*(.+?)\*[)）]", line)
            outside = re.sub(r"[(（]\*(.+?)\*[)）]", "", line)
            assert not ENGINEERING.search(outside), (item, outside)
            for w in words.get(item, ()):
                assert w in outside, (item, w, line)
            for w in tech.get(item, ()):
                assert any(w in h for h in hint), (item, w, hint)


def test_every_panel_key_is_in_both_catalogues_and_the_chinese_one_is_chinese():
    en, zh = catalogue("en"), catalogue("zh")
    keys = [k for k in en if k.startswith("scene3d.")]
    assert len(keys) >= 12 and all(k in zh for k in keys)
    assert all(zh[k] != en[k] for k in keys)
    assert en["scene3d.title"] == "Rehab Console 3D"  # the label viser is started with


@pytest.mark.http
def test_the_console_asks_for_the_panel_in_its_language_and_a_connected_viewer_gets_it(viewer_server):  # noqa: F811
    # the console page opens /viewer/?lang=<its language>; a viewer gets the panel (and its
    # title) in it, whether it connects afterwards or was already connected
    app, base = viewer_server
    scene = app.state.scene
    ws = base.replace("http://", "ws://") + "/viewer"
    zh = [text("zh", k) for k in ("scene3d.title", "scene3d.view", "scene3d.side", "scene3d.both",
                                  "scene3d.legend")] + ["金色杆"]
    try:
        assert httpx.get(base + "/viewer/?lang=zh", timeout=30).status_code == 200
        assert scene.lang == "zh"
        got = asyncio.run(_gui_bytes(ws, 3.0))
        assert all(w.encode() in got for w in zh), [w for w in zh if w.encode() not in got]
        assert b"Side view" not in got and b"Both legs" not in got and b"gold rod" not in got
        # an unknown language changes nothing
        assert httpx.get(base + "/viewer/?lang=fr", timeout=30).status_code == 200
        assert scene.lang == "zh"

        # a viewer connected in zh sees the panel switch when an English page opens the view
        async def switch_while_connected() -> bytes:
            watch = asyncio.create_task(_gui_bytes(ws, 6.0))
            await asyncio.sleep(2.5)
            async with httpx.AsyncClient() as c:
                assert (await c.get(base + "/viewer/?lang=en", timeout=30)).status_code == 200
            return await watch

        got = asyncio.run(switch_while_connected())
        assert scene.lang == "en"
        assert "侧视图".encode() in got and b"Side view" in got and b"Legend" in got
        assert got.rindex(b"Side view") > got.rindex("侧视图".encode())  # English came after
    finally:
        scene.set_language("en")


# -- phones: the panel's legend starts folded (issue 14 item 3) -------------------------------


def _folders(scene) -> dict[str, bool]:
    """label -> expand_by_default of the server's folders of the panel."""
    return {f.label: bool(f.expand_by_default) for f in scene._gui_folders}


def _legends(scene) -> dict[int, tuple[str, bool]]:
    """client id -> (label, expand_by_default) of each viewer's legend folder."""
    return {cid: (e.folder.label, bool(e.folder.expand_by_default)) for cid, e in scene._legends.items()}


@pytest.mark.parametrize("which", ["leg", "ankle"])
def test_each_viewer_has_its_own_legend_folded_on_a_phone_open_on_a_wider_canvas_in_either_language(which):
    from app.viewer.ankle import AnkleScene
    from app.viewer.base import COMPACT_MAX_PX

    sc = OrthosisScene(port=free_port()) if which == "leg" else AnkleScene(port=free_port())
    prefix = "scene3d" if which == "leg" else "ankle.scene"
    try:
        sc.start()
        en = lambda k: text("en", f"{prefix}.{k}")  # noqa: E731
        zh = lambda k: text("zh", f"{prefix}.{k}")  # noqa: E731
        assert _folders(sc) == {en("view"): True} and _legends(sc) == {}  # no viewer yet
        phone = Viewer(sc, 1, COMPACT_MAX_PX - 1)
        sc._fit_panel_to(phone)
        assert _legends(sc) == {1: (en("legend"), False)}
        # a tablet, then a viewer whose size is not known yet, connect while the phone
        # watches: each gets its own legend open, and the phone's stays folded
        sc._fit_panel_to(Viewer(sc, 2, COMPACT_MAX_PX))
        sc._fit_panel_to(Viewer(sc, 3, 0))
        assert _legends(sc) == {1: (en("legend"), False), 2: (en("legend"), True), 3: (en("legend"), True)}
        assert sc.legend_folded() == {1: True, 2: False, 3: False}
        sc.set_language("zh")  # a language switch keeps every viewer's fold
        assert _folders(sc) == {zh("view"): True}
        assert _legends(sc) == {1: (zh("legend"), False), 2: (zh("legend"), True), 3: (zh("legend"), True)}
        sc.set_language("en")
        sc._forget_client(phone)  # the phone has gone
        assert _legends(sc) == {2: (en("legend"), True), 3: (en("legend"), True)}
        before = sc._legends[3].folder
        sc._fit_panel_to(Viewer(sc, 3, COMPACT_MAX_PX - 100))  # a client id again: redrawn, once
        assert _legends(sc) == {2: (en("legend"), True), 3: (en("legend"), False)}
        assert before not in _all_folders(sc) and sc._legends[3].folder in _all_folders(sc)
    finally:
        sc.stop()
    assert sc.legend_folded() == {}  # the viewers go with the server


def _all_folders(scene) -> list:
    """Every folder of the GUI tree the fake viewers share with the server."""
    out = []

    def walk(container) -> None:
        for child in container._children.values():
            if hasattr(child, "_children"):
                if hasattr(child, "expand_by_default"):
                    out.append(child)
                walk(child)

    walk(scene.server.gui._container_handle_from_uuid["root"])
    return out


async def _gui_after_camera(url: str, width: int, height: int, seconds: float) -> list[dict]:
    """Connect to viser as a browser whose canvas is ``width`` x ``height`` px would (its first
    message is its camera, with the canvas size), and collect what viser sends."""
    from tests.app.test_viewer import decode_frame, viser_frames

    got: list[dict] = []
    async for data in viser_frames(url, seconds, canvas=(width, height)):
        got += decode_frame(data)
    return got


def _legend_folder_states(messages: list[dict], label: str) -> list[bool]:
    """expand_by_default of every legend folder viser sent, in order."""
    return [bool(m["props"]["expand_by_default"]) for m in messages
            if m.get("type") == "GuiFolderMessage" and m.get("props", {}).get("label") == label]


@pytest.mark.http
def test_a_phone_and_a_desktop_watching_at_once_each_keep_their_own_legend(viewer_server):  # noqa: F811
    # through the console's proxy, a viewer whose canvas is a phone's (355 px: the console's
    # frame at 390x844) gets its legend folded, a desktop's (1200 px) open; viser's GUI is the
    # server's, but each viewer's legend folder is its own (client-scoped): a desktop that
    # connects while the phone watches leaves the phone's folded (before, the last viewer to
    # connect folded or opened it for all of them)
    app, base = viewer_server
    ws = base.replace("http://", "ws://") + "/viewer"
    legend = text("en", "scene3d.legend")
    assert httpx.get(base + "/viewer/?lang=en", timeout=30).status_code == 200

    async def both() -> tuple[list[dict], list[dict]]:
        phone = asyncio.create_task(_gui_after_camera(ws, 355, 520, 7.0))
        await asyncio.sleep(3.0)
        desk = await _gui_after_camera(ws, 1200, 640, 3.0)
        return await phone, desk

    phone, desk = asyncio.run(both())
    assert _legend_folder_states(phone, legend) == [False]  # its own, once: nothing re-sent
    assert _legend_folder_states(desk, legend) == [True]
