"""A sharded `mapit curate` into an S3-compatible store equals one run on disk.

moto's S3 server (PyPI, started here on 127.0.0.1) plays the store; boto3,
the store's own client, makes the bucket and reads every object back. Three
shards write to `s3://mapit-test/runs/gj`, each from its own work folder
(as on three machines); shard 1 is killed with SIGKILL in the middle once
and rerun from a fresh work folder (another machine taking over), which must
resume from what the store holds. After `--finalize`, the bucket holds,
object by object, the files of one unsharded run to a local folder, plus the
job's own `shards/` reports and nothing else; and the job's requests per kept
pair stay within 5 % of the unsharded run's.

usage: python3 tests/s3/check.py MAPIT   (built with --features fixtures)
"""

import os
import re
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import boto3

ROOT = Path(__file__).resolve().parents[2]
BUCKET, PREFIX = "mapit-test", "runs/gj"


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_for(what, check, limit=60):
    t = time.time()
    while time.time() - t < limit:
        if check():
            return
        time.sleep(0.1)
    raise SystemExit(f"timed out waiting for {what}")


def start(cmd, log):
    return subprocess.Popen(cmd, stdout=open(log, "w"), stderr=subprocess.STDOUT)


def main():
    mapit = os.path.realpath(sys.argv[1])
    procs = []
    with tempfile.TemporaryDirectory() as t:
        tmp = Path(t)
        try:
            run(mapit, tmp, procs)
        finally:
            for p in procs:
                p.kill()


def run(mapit, tmp, procs):
    port = free_port()
    procs.append(start([sys.executable, "-m", "moto.server", "-H", "127.0.0.1", "-p", str(port)], tmp / "moto.log"))
    endpoint = f"http://127.0.0.1:{port}"
    creds = dict(AWS_ACCESS_KEY_ID="testing", AWS_SECRET_ACCESS_KEY="testing", AWS_REGION="us-east-1")
    s3 = boto3.client("s3", endpoint_url=endpoint, region_name="us-east-1",
                      aws_access_key_id="testing", aws_secret_access_key="testing")

    def up():
        try:
            s3.list_buckets()
            return True
        except Exception:
            return False

    wait_for("moto", up)
    s3.create_bucket(Bucket=BUCKET)

    log = tmp / "standin.log"
    config = tmp / "curate.toml"
    procs.append(start([mapit, "fixtures", "serve", "--dir", str(ROOT / "tests/fixtures"), "--port", "0",
                        "--replicas", "24", "--replica-step-m", "120", "--curate-config", str(config)], log))
    wait_for("the stand-in", lambda: "curate config in" in log.read_text())
    with open(config, "a") as f:
        f.write("[limits]\nconcurrency = 1\n")
    env = dict(os.environ, MAPILLARY_TOKEN="MLY|4242424242|s3TestToken0123456789abcdef",
               AWS_ENDPOINT_URL=endpoint, AWS_ALLOW_HTTP="true", **creds)
    url = f"s3://{BUCKET}/{PREFIX}"

    def curate(*args, check=True):
        r = subprocess.run([mapit, "curate", "--config", str(config), "-q", *args],
                           env=env, capture_output=True, text=True)
        if check:
            assert r.returncode == 0, f"{args}: {r.stdout}{r.stderr}"
        return r

    one = tmp / "one"
    one_out = curate("--out", str(one)).stdout
    ratio_one = per_pair(one_out)
    pairs = int(re.search(r"for (\d+) kept", one_out).group(1))

    # Shard 1 first, killed once it has sent some photos.
    p = subprocess.Popen([mapit, "curate", "--config", str(config), "-q", "--out", url,
                          "--work", str(tmp / "w1-killed"), "--shard", "1/3"],
                         env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)

    def some_photos():
        r = s3.list_objects_v2(Bucket=BUCKET, Prefix=f"{PREFIX}/grand_junction/images/")
        return r.get("KeyCount", 0) >= 3 or p.poll() is not None

    wait_for("shard 1's first photos", some_photos, 120)
    killed = p.poll() is None
    if killed:
        p.send_signal(signal.SIGKILL)
        p.wait()
    partial = s3.list_objects_v2(Bucket=BUCKET, Prefix=f"{PREFIX}/grand_junction/images/").get("KeyCount", 0)
    # A finalize now names the missing shards and writes nothing.
    r = curate("--out", url, "--work", str(tmp / "wf0"), "--finalize", check=False)
    assert r.returncode != 0 and "no shard report" in r.stderr, r.stderr
    # Shard 1 again from a fresh work folder (another machine), then 0 and 2.
    for k, work in [(1, "w1"), (0, "w0"), (2, "w2")]:
        out = curate("--out", url, "--work", str(tmp / work), "--shard", f"{k}/3").stdout
        assert f"shard {k}/3" in out, out
    ratio_job = per_pair(curate("--out", url, "--work", str(tmp / "wf"), "--finalize").stdout)

    objects = {}
    for page in s3.get_paginator("list_objects_v2").paginate(Bucket=BUCKET, Prefix=f"{PREFIX}/"):
        for o in page.get("Contents", []):
            rel = o["Key"][len(PREFIX) + 1:]
            objects[rel] = s3.get_object(Bucket=BUCKET, Key=o["Key"])["Body"].read()
    files = {str(f.relative_to(one)): f.read_bytes() for f in one.rglob("*") if f.is_file()}
    extra = sorted(k for k in objects if k not in files and not k.startswith("shards/"))
    missing = sorted(k for k in files if k not in objects)
    differ = sorted(k for k in files if k in objects and objects[k] != files[k])
    assert not (extra or missing or differ), f"extra {extra[:5]} missing {missing[:5]} differ {differ[:5]}"
    assert not [k for k in objects if k.endswith(".tmp")]
    # A part killed with -9 loses the counts of its last half second (its log
    # is written every 500 ms and as its set-up ends): at most the photos it
    # had sent.
    lost = partial / pairs if killed else 0.0
    assert ratio_one - lost - 0.05 * ratio_one <= ratio_job <= 1.05 * ratio_one, (ratio_job, ratio_one, lost)
    print(f"s3: 3 shards (shard 1 {'killed with SIGKILL after ' + str(partial) + ' photos and ' if killed else ''}"
          f"rerun elsewhere) and finalize in {url} equal one run on disk: {len(files)} objects; "
          f"{ratio_job:.3f} requests per pair against {ratio_one:.3f}")


def per_pair(stdout):
    m = re.search(r"([0-9.]+) requests per pair", stdout)
    assert m, stdout
    return float(m.group(1))


if __name__ == "__main__":
    main()
