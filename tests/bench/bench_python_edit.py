#!/usr/bin/env python3
"""A Python edit of one face against the same edit called in C++ in the same process (target: within 10%).

    PYTHONPATH=build/python /usr/bin/python3 tests/bench/bench_python_edit.py MODEL [--repeats 50]

Both loops run the editor the model shares (its moved sets made by a first, untimed edit); the medians
differ by what crossing into Python costs: the face copied in, the request parsed, the result handed out.
"""
import argparse
import statistics
import time

import partface


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("model")
    p.add_argument("--repeats", type=int, default=50)
    a = p.parse_args()
    m = partface.Model.load(a.model)
    V, _ = m.reference
    for changes in ({"NB": 3.0}, {"LL": 5.0}, {"FH": 3.0}):
        m.edit(V, changes)  # the moved set, made once
        py = []
        for _ in range(a.repeats):
            t0 = time.perf_counter()
            m.edit(V, changes)
            py.append(time.perf_counter() - t0)
        cpp = partface._partface._edit_seconds_in_cpp(m, V, changes, a.repeats)
        ratio = statistics.median(py) / statistics.median(cpp)
        print(f"{list(changes)[0]:>3s}: Python {1e3 * statistics.median(py):8.3f} ms, C++ "
              f"{1e3 * statistics.median(cpp):8.3f} ms (medians of {a.repeats}): x{ratio:.3f}")


if __name__ == "__main__":
    main()
