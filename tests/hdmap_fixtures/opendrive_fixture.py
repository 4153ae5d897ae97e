"""A small OpenDRIVE 1.6 map with one road per geometry type, width polynomials, two lane sections and a junction.

Roads (all with lane -1 of type driving on the right; widths and offsets below):

- "1": line 50 m along +x from (0, 0), then an arc of radius ``R_M`` turning left for 50 m; two lane sections
  (s = 0, s = 50) with lanes +1 (width ``W_LEFT_M``) and -1 (width ``W_RIGHT_M``) linked across them, and a
  sidewalk -2; elevation z = ``Z0_M`` + ``DZ`` · s.
- "2": an Euler spiral, curvature from ``K0`` to ``K1`` over ``SPIRAL_M``, lane -1 width ``W_RIGHT_M``.
- "3": a line with laneOffset ``OFFSET_M`` and lane -1 of width ``WIDTH_POLY`` (a + b·ds + c·ds² + d·ds³).
- "4": poly3 v(u) = ``POLY3`` (length by numerical integration), lane -1 width ``W_RIGHT_M``.
- "5": paramPoly3 normalized u = ``PP_U``·p, v = ``PP_V``·p², lane -1; "9": the same, pRange arcLength.
- "6" → junction "100" → "8": road 6 runs +x to (220, 0); connecting road "7" (junction 100) is a left quarter
  circle of radius 20 to (240, 20); road "8" runs from (240, 40) down to (240, 20), ending in the junction
  (so road 7 meets road 8 at its *end*). Two lanes each (+1, -1).

Expected successors: 6_0_-1 → 7_0_-1 → 8_0_1 and 8_0_-1 → 7_0_1 → 6_0_1; 1_0_-1 → 1_1_-1 and 1_1_1 → 1_0_1.
"""

from __future__ import annotations

import math
from pathlib import Path

from scipy.integrate import quad

GEO_REFERENCE = "+proj=tmerc +lat_0=49.0 +lon_0=8.4 +k=1 +x_0=0 +y_0=0 +ellps=WGS84 +units=m +no_defs"
R_M = 50.0
W_LEFT_M = 3.0
W_RIGHT_M = 3.5
Z0_M, DZ = 2.0, 0.01
K0, K1, SPIRAL_M = 0.0, 0.04, 40.0
OFFSET_M = 0.5
WIDTH_POLY = (3.0, 0.02, 0.001, -1e-5)
LINE3_M = 40.0
POLY3 = (0.0, 0.0, 0.004, -2e-5)
POLY3_U_M = 40.0
PP_U, PP_V = 30.0, 6.0


def poly3_length_m() -> float:
    a, b, c, d = POLY3
    return quad(lambda u: math.hypot(1.0, b + 2 * c * u + 3 * d * u * u), 0.0, POLY3_U_M)[0]


def param_poly3_length_m() -> float:
    return quad(lambda p: math.hypot(PP_U, 2 * PP_V * p), 0.0, 1.0)[0]


def _lane(lane_id: int, width: tuple[float, ...] | float, kind: str = "driving", pred=None, succ=None) -> str:
    w = width if isinstance(width, tuple) else (width, 0.0, 0.0, 0.0)
    link = ""
    if pred is not None or succ is not None:
        link = (
            "<link>"
            + (f'<predecessor id="{pred}"/>' if pred is not None else "")
            + (f'<successor id="{succ}"/>' if succ is not None else "")
            + "</link>"
        )
    return (
        f'<lane id="{lane_id}" type="{kind}" level="false">{link}'
        f'<width sOffset="0" a="{w[0]}" b="{w[1]}" c="{w[2]}" d="{w[3]}"/></lane>'
    )


def _section(s: float, left: list[str], right: list[str]) -> str:
    out = f'<laneSection s="{s}">'
    if left:
        out += "<left>" + "".join(left) + "</left>"
    out += '<center><lane id="0" type="none" level="false"/></center>'
    if right:
        out += "<right>" + "".join(right) + "</right>"
    return out + "</laneSection>"


def _road(
    rid: str, length: float, geometry: str, sections: str, link: str = "", junction: str = "-1", extra: str = ""
) -> str:
    return (
        f'<road name="r{rid}" length="{length!r}" id="{rid}" junction="{junction}"><link>{link}</link>'
        f"<planView>{geometry}</planView>{extra}<lanes>{sections}</lanes></road>"
    )


def opendrive_xml(geo_reference: str | None = GEO_REFERENCE, offset: tuple[float, float, float] | None = None) -> str:
    arc_len = 50.0
    pp_len = param_poly3_length_m()
    header_geo = f"<geoReference><![CDATA[{geo_reference}]]></geoReference>" if geo_reference else ""
    header_off = f'<offset x="{offset[0]}" y="{offset[1]}" z="0" hdg="{offset[2]}"/>' if offset else ""
    roads = [
        _road(
            "1",
            50.0 + arc_len,
            '<geometry s="0" x="0" y="0" hdg="0" length="50"><line/></geometry>'
            f'<geometry s="50" x="50" y="0" hdg="0" length="{arc_len}"><arc curvature="{1 / R_M!r}"/></geometry>',
            _section(
                0.0,
                [_lane(1, W_LEFT_M, pred=None, succ=1)],
                [_lane(-1, W_RIGHT_M, succ=-1), _lane(-2, 2.0, "sidewalk", succ=-2)],
            )
            + _section(
                50.0, [_lane(1, W_LEFT_M, pred=1)], [_lane(-1, W_RIGHT_M, pred=-1), _lane(-2, 2.0, "sidewalk", pred=-2)]
            ),
            extra=f'<elevationProfile><elevation s="0" a="{Z0_M}" b="{DZ}" c="0" d="0"/></elevationProfile>',
        ),
        _road(
            "2",
            SPIRAL_M,
            f'<geometry s="0" x="0" y="-100" hdg="0" length="{SPIRAL_M}">'
            f'<spiral curvStart="{K0}" curvEnd="{K1}"/></geometry>',
            _section(0.0, [], [_lane(-1, W_RIGHT_M)]),
        ),
        _road(
            "3",
            LINE3_M,
            f'<geometry s="0" x="0" y="-200" hdg="0" length="{LINE3_M}"><line/></geometry>',
            f'<laneOffset s="0" a="{OFFSET_M}" b="0" c="0" d="0"/>' + _section(0.0, [], [_lane(-1, WIDTH_POLY)]),
        ),
        _road(
            "4",
            poly3_length_m(),
            f'<geometry s="0" x="0" y="-300" hdg="0" length="{poly3_length_m()!r}">'
            f'<poly3 a="{POLY3[0]}" b="{POLY3[1]}" c="{POLY3[2]}" d="{POLY3[3]}"/></geometry>',
            _section(0.0, [], [_lane(-1, W_RIGHT_M)]),
        ),
        _road(
            "5",
            pp_len,
            f'<geometry s="0" x="0" y="-400" hdg="0" length="{pp_len!r}">'
            f'<paramPoly3 aU="0" bU="{PP_U}" cU="0" dU="0" aV="0" bV="0" cV="{PP_V}" dV="0" pRange="normalized"/>'
            "</geometry>",
            _section(0.0, [], [_lane(-1, W_RIGHT_M)]),
        ),
        _road(
            "9",
            pp_len,
            f'<geometry s="0" x="0" y="-500" hdg="0" length="{pp_len!r}">'
            f'<paramPoly3 aU="0" bU="{PP_U / pp_len!r}" cU="0" dU="0" aV="0" bV="0" '
            f'cV="{PP_V / pp_len**2!r}" dV="0" pRange="arcLength"/></geometry>',
            _section(0.0, [], [_lane(-1, W_RIGHT_M)]),
        ),
        _road(
            "6",
            20.0,
            '<geometry s="0" x="200" y="0" hdg="0" length="20"><line/></geometry>',
            _section(0.0, [_lane(1, W_LEFT_M)], [_lane(-1, W_LEFT_M)]),
            link='<successor elementType="junction" elementId="100"/>',
        ),
        _road(
            "7",
            math.pi / 2 * 20.0,
            f'<geometry s="0" x="220" y="0" hdg="0" length="{math.pi / 2 * 20.0!r}"><arc curvature="0.05"/></geometry>',
            _section(0.0, [_lane(1, W_LEFT_M, pred=1, succ=-1)], [_lane(-1, W_LEFT_M, pred=-1, succ=1)]),
            link='<predecessor elementType="road" elementId="6" contactPoint="end"/>'
            '<successor elementType="road" elementId="8" contactPoint="end"/>',
            junction="100",
        ),
        _road(
            "8",
            20.0,
            f'<geometry s="0" x="240" y="40" hdg="{-math.pi / 2!r}" length="20"><line/></geometry>',
            _section(0.0, [_lane(1, W_LEFT_M)], [_lane(-1, W_LEFT_M)]),
            link='<successor elementType="junction" elementId="100"/>',
        ),
    ]
    junction = (
        '<junction id="100" name="j">'
        '<connection id="0" incomingRoad="6" connectingRoad="7" contactPoint="start">'
        '<laneLink from="-1" to="-1"/></connection>'
        '<connection id="1" incomingRoad="8" connectingRoad="7" contactPoint="end">'
        '<laneLink from="-1" to="1"/></connection></junction>'
    )
    return (
        '<?xml version="1.0" encoding="UTF-8"?>\n<OpenDRIVE><header revMajor="1" revMinor="6" name="fixture">'
        f"{header_geo}{header_off}</header>" + "".join(roads) + junction + "</OpenDRIVE>\n"
    )


def write_opendrive(path: str | Path, **kwargs) -> Path:
    p = Path(path)
    p.write_text(opendrive_xml(**kwargs))
    return p


if __name__ == "__main__":  # python -m tests.hdmap_fixtures.opendrive_fixture OUT.xodr
    import sys

    print(write_opendrive(sys.argv[1] if len(sys.argv) > 1 else "fixture.xodr"))
