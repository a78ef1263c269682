"""A minimal BVH reader for the examples: the skeleton as mocast.v1 Joint
messages and the frames as lists of floats."""

CHANNELS = {"Xposition": 1, "Yposition": 2, "Zposition": 3,
            "Xrotation": 4, "Yrotation": 5, "Zrotation": 6}


def read_bvh(path, pb2):
    """Returns (joints, frame_time_s, frames) of a BVH file."""
    tokens = open(path).read().split()
    joints, stack, i = [], [], 0
    while tokens[i] != "MOTION":
        t = tokens[i]
        if t in ("ROOT", "JOINT"):
            parent = stack[-1] if stack else -1
            joints.append(pb2.Joint(name=tokens[i + 1], parent=parent))
            i += 2
        elif t == "End":  # End Site { OFFSET x y z }
            joints[stack[-1]].end_site.extend(map(float, tokens[i + 4:i + 7]))
            i += 8
        elif t == "{":
            stack.append(len(joints) - 1)
            i += 1
        elif t == "}":
            stack.pop()
            i += 1
        elif t == "OFFSET":
            joints[stack[-1]].offset.extend(map(float, tokens[i + 1:i + 4]))
            i += 4
        elif t == "CHANNELS":
            n = int(tokens[i + 1])
            joints[stack[-1]].channels.extend(
                CHANNELS[c] for c in tokens[i + 2:i + 2 + n])
            i += 2 + n
        else:  # HIERARCHY
            i += 1
    num_frames, frame_time = int(tokens[i + 2]), float(tokens[i + 5])
    values = list(map(float, tokens[i + 6:]))
    width = len(values) // num_frames
    frames = [values[f * width:(f + 1) * width] for f in range(num_frames)]
    return joints, frame_time, frames
