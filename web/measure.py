#!/usr/bin/env python3
"""Measures the page's own render times in headless Chromium (real time, not
--virtual-time-budget, which freezes performance.now()). Talks to Chromium over
--remote-debugging-pipe so it needs nothing beyond Python. Usage, with dist/
served: python3 web/measure.py http://127.0.0.1:8080/"""
import json, os, subprocess, sys, tempfile, time
url = sys.argv[1]
r1, w1 = os.pipe()  # chrome reads fd 3
r2, w2 = os.pipe()  # chrome writes fd 4
def pre():
    a = os.dup(r1); b = os.dup(w2); os.dup2(a, 3); os.dup2(b, 4)
p = subprocess.Popen(["chromium", "--headless=new", "--no-sandbox", "--disable-gpu",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
    "--no-first-run", "--user-data-dir=" + tempfile.mkdtemp(), "--remote-debugging-pipe",
    "--window-size=1200,800", "about:blank"], preexec_fn=pre, pass_fds=(),
    stderr=subprocess.DEVNULL, close_fds=False)
os.close(r1); os.close(w2)
out = os.fdopen(w1, "wb", buffering=0); inp = os.fdopen(r2, "rb", buffering=0)
buf = b""; nid = 0
def send(method, params=None, session=None):
    global nid, buf
    nid += 1
    msg = {"id": nid, "method": method, "params": params or {}}
    if session: msg["sessionId"] = session
    out.write(json.dumps(msg).encode() + b"\0")
    while True:
        while b"\0" not in buf:
            buf += inp.read(65536)
        m, buf = buf.split(b"\0", 1)
        m = json.loads(m)
        if m.get("id") == nid:
            return m
t = send("Target.createTarget", {"url": "about:blank"})["result"]["targetId"]
s = send("Target.attachToTarget", {"targetId": t, "flatten": True})["result"]["sessionId"]
send("Page.enable", session=s)
send("Page.navigate", {"url": url}, session=s)
def ev(js):
    r = send("Runtime.evaluate", {"expression": js, "awaitPromise": True, "returnByValue": True}, session=s)
    return r.get("result", {}).get("result", {}).get("value", r)
for _ in range(100):
    time.sleep(0.2)
    v = ev("document.querySelector('.timing') ? document.querySelector('.timing').textContent : ''")
    if isinstance(v, str) and v.startswith("Rendered"): break
print("status:", ev("document.querySelector('.status').textContent"))
print("first:", v)
js = """(async () => {
  const inp = document.querySelector('input[type=range]');
  const out = [];
  for (let h = 0; h < 360; h += 5) {
    inp.value = String(h); inp.dispatchEvent(new Event('input', {bubbles: true}));
    await new Promise(r => requestAnimationFrame(() => setTimeout(r, 0)));
    out.push(document.querySelector('.timing').textContent);
  }
  const sel = document.querySelector('select');
  sel.value = 'mia-2024'; sel.dispatchEvent(new Event('change', {bubbles: true}));
  await new Promise(r => requestAnimationFrame(() => setTimeout(r, 0)));
  out.push('MIA ' + document.querySelector('.timing').textContent);
  for (let h = 0; h < 360; h += 5) {
    inp.value = String(h); inp.dispatchEvent(new Event('input', {bubbles: true}));
    await new Promise(r => requestAnimationFrame(() => setTimeout(r, 0)));
    out.push('MIA ' + document.querySelector('.timing').textContent);
  }
  const err = [...document.querySelectorAll('.error')].map(e => e.textContent);
  return {out, err};
})()"""
res = ev(js)
print(json.dumps(res)[:400])
import re
for tag in ("", "MIA "):
    ms = [float(m.group(1)) for x in res["out"] if x.startswith(tag) and (tag or not x.startswith("MIA"))
          for m in [re.search(r"Rendered in ([0-9.]+) ms", x)] if m]
    ms.sort()
    print(tag or "mapit ", "n", len(ms), "median", ms[len(ms)//2], "min", ms[0], "max", ms[-1])
print([x for x in res["out"] if "first" in x])
send("Browser.close")
p.wait(timeout=10)
