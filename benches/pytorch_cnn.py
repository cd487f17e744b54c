#!/usr/bin/env python3
"""The gesture CNN in PyTorch, for comparison with `myoteleop bench train|infer`.

Same model (tests/fixtures/make_torch_cnn_fixture.py), 2 threads, batch 64, Adam defaults,
random data of --windows windows and 10 classes, one untimed warm-up batch; then inference of
one window (batch 1, eval mode, no_grad) --iterations times.
Prints JSON {"samples_per_s", "median_us", "p99_us", ...}; "samples_per_cpu_s" divides by the
process CPU time of the training loop (all threads), which other jobs on the machine barely
change (OpenMP's spin-waiting threads count, as they do in `myoteleop bench train`'s figure).
"""
import argparse
import json
import time

import numpy as np
import torch
import torch.nn as nn


class Net(nn.Module):
    def __init__(self, k):
        super().__init__()
        self.conv1 = nn.Conv2d(1, 128, 3, padding=1)
        self.bn1 = nn.BatchNorm2d(128)
        self.conv2 = nn.Conv2d(128, 128, 3, padding=1)
        self.bn2 = nn.BatchNorm2d(128)
        self.fc1 = nn.Linear(128 * 8 * 16, 128)
        self.fc2 = nn.Linear(128, k)

    def forward(self, x):
        x = torch.relu(self.bn1(self.conv1(x)))
        x = torch.relu(self.bn2(self.conv2(x)))
        x = torch.relu(self.fc1(torch.flatten(x, 1)))
        return self.fc2(x)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--windows", type=int, default=4096)
    ap.add_argument("--iterations", type=int, default=2000)
    ap.add_argument("--threads", type=int, default=2)
    a = ap.parse_args()
    torch.set_num_threads(a.threads)
    torch.manual_seed(1)
    k, batch = 10, 64
    batches = max((a.windows + batch - 1) // batch, 1)
    x = torch.randn(batch * (batches + 1), 1, 8, 16)
    y = torch.randint(0, k, (batch * (batches + 1),))
    net = Net(k)
    opt = torch.optim.Adam(net.parameters())
    net.train()

    def step(i):
        xb, yb = x[i * batch:(i + 1) * batch], y[i * batch:(i + 1) * batch]
        opt.zero_grad()
        loss = nn.functional.cross_entropy(net(xb), yb)
        loss.backward()
        opt.step()
        return loss.item()

    step(0)
    t0, c0 = time.perf_counter(), time.process_time()
    for i in range(1, batches + 1):
        step(i)
    train_s = time.perf_counter() - t0
    train_cpu_s = time.process_time() - c0

    net.eval()
    one = torch.randn(16, 1, 1, 8, 16)
    times = []
    with torch.no_grad():
        for i in range(16):
            net(one[i])
        for i in range(a.iterations):
            t = time.perf_counter()
            net(one[i % 16]).softmax(1)
            times.append((time.perf_counter() - t) * 1e6)
    times.sort()
    p99 = times[min(len(times) - 1, int(np.ceil(0.99 * len(times))) - 1)]
    print(json.dumps({
        "samples_per_s": batches * batch / train_s,
        "cpu_seconds": train_cpu_s,
        "samples_per_cpu_s": batches * batch / train_cpu_s,
        "median_us": times[len(times) // 2],
        "p99_us": p99,
        "windows": batches * batch,
        "threads": a.threads,
        "torch": torch.__version__,
    }))


if __name__ == "__main__":
    main()
