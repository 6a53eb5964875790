"""The tablet member: a person on a web page joins the team (gateway.py), the page's views and controls
for kitting (kitting.py) and fetch/build (fetchbuild.py), the WebSocket bridge (bridge.py), and what the
launcher does for tablets (launch.py). The page itself is plain files under deploy/web/tablet/."""
