"""Fails if docs/API.md misses an RPC, a message, a field or an enum value
of proto/mocast/v1/mocast.proto, so that the page cannot drift from the
API: each RPC and message needs its own `### Name` section, each field its
name in backticks inside its message's section, each enum value its name in
the enum's section.

Usage: api_doc_test.py PROTO API_MD
"""
import re
import sys

proto_path, doc_path = sys.argv[1:3]
proto = re.sub(r"//[^\n]*", "", open(proto_path).read())
doc = open(doc_path).read()


def section(name):
    """The text of `### name` up to the next heading, or None."""
    m = re.search(r"^### " + re.escape(name) + r"\s*$(.*?)(?=^##|\Z)", doc,
                  re.M | re.S)
    return m.group(1) if m else None


def blocks(keyword):
    """(name, body) of every top-level `keyword Name { ... }`."""
    out = []
    for m in re.finditer(keyword + r"\s+(\w+)\s*\{", proto):
        depth, i = 1, m.end()
        while depth:
            depth += {"{": 1, "}": -1}.get(proto[i], 0)
            i += 1
        out.append((m.group(1), proto[m.end():i - 1]))
    return out


missing = []
rpcs = re.findall(r"\brpc\s+(\w+)\s*\(", proto)
for rpc in rpcs:
    if section(rpc) is None:
        missing.append(f"RPC {rpc}: no '### {rpc}' section")
messages = blocks("message")
for name, body in messages:
    text = section(name)
    if text is None:
        missing.append(f"message {name}: no '### {name}' section")
        continue
    for field in re.findall(r"(?:^|[;{\s])(?:repeated\s+)?[\w.]+\s+(\w+)\s*="
                            r"\s*\d+\s*;", body):
        if f"`{field}`" not in text:
            missing.append(f"field {name}.{field} not in its section")
enums = blocks("enum")
for name, body in enums:
    text = section(name)
    if text is None:
        missing.append(f"enum {name}: no '### {name}' section")
        continue
    for value in re.findall(r"(\w+)\s*=\s*\d+\s*;", body):
        if value not in text:
            missing.append(f"enum value {name}.{value} not in its section")

print(f"{len(rpcs)} RPCs, {len(messages)} messages, {len(enums)} enums "
      f"checked against {doc_path}")
if not rpcs or not messages:
    missing.append("nothing parsed from the .proto")
for m in missing:
    print("MISSING:", m)
sys.exit(1 if missing else 0)
