#!/usr/bin/env python3
"""Independent reader of re-gait's animated SVG: parses it as XML and dumps what it draws.

    python svg_dump.py ANIMATION.svg OUT.json

Parsing is the standard library's xml.etree.ElementTree, so a document that is not well-formed
XML fails here (exit 1, the parser's message on stderr). The dump is plain data, interpreted by
the Rust test (tests/animation.rs):

    {"root": {attribute: value},                       # the <svg> element's attributes
     "elements": [{"tag", "id", "attrs", "text",       # every element with an id, data-phase
                   "animations": [{attribute: value}]} # or data-frame, with its <animate>s
                  ...]}

Tags are given without the SVG namespace.
"""

import json
import sys
import xml.etree.ElementTree as ET

SVG = "{http://www.w3.org/2000/svg}"


def local(tag):
    return tag[len(SVG):] if tag.startswith(SVG) else tag


def main(argv):
    if len(argv) != 3:
        print("usage: svg_dump.py ANIMATION.svg OUT.json", file=sys.stderr)
        return 2
    try:
        root = ET.parse(argv[1]).getroot()
    except ET.ParseError as e:
        print(f"{argv[1]} is not well-formed XML: {e}", file=sys.stderr)
        return 1
    if local(root.tag) != "svg" or not root.tag.startswith(SVG):
        print(f"root element is {root.tag!r}, not an SVG <svg>", file=sys.stderr)
        return 1
    elements = []
    for el in root.iter():
        a = el.attrib
        if "id" not in a and "data-phase" not in a and "data-frame" not in a:
            continue
        elements.append({
            "tag": local(el.tag),
            "id": a.get("id", ""),
            "attrs": dict(a),
            "text": (el.text or "").strip(),
            "animations": [dict(c.attrib) for c in el if local(c.tag) == "animate"],
        })
    with open(argv[2], "w") as fh:
        json.dump({"root": dict(root.attrib), "elements": elements}, fh)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
