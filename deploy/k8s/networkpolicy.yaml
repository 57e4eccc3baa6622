# Nothing in the namespace accepts connections unless a policy below admits them: the back end from anywhere
# (the one exposed Service), the broker from the namespace's pods, ingest's WHEP signalling from the back end's
# proxy and its WebRTC media (UDP) from the officers' network, the database from the back end and the replica-set
# job, and each cluster's members from each other. Egress stays open.
apiVersion: networking.k8s.io/v1
kind: NetworkPolicy
metadata:
  name: default-deny-ingress
spec:
  podSelector: {}
  policyTypes: ["Ingress"]
---
apiVersion: networking.k8s.io/v1
kind: NetworkPolicy
metadata:
  name: backend-from-anywhere
spec:
  podSelector:
    matchLabels:
      app.kubernetes.io/name: backend
  policyTypes: ["Ingress"]
  ingress:
    - ports:
        - {port: http, protocol: TCP}
---
apiVersion: networking.k8s.io/v1
kind: NetworkPolicy
metadata:
  name: broker-from-namespace
spec:
  podSelector:
    matchLabels:
      app.kubernetes.io/name: emqx
  policyTypes: ["Ingress"]
  ingress:
    - from:
        - podSelector: {}
      ports:
        - {port: mqtt, protocol: TCP}
        - {port: mqtts, protocol: TCP}
    - from:
        - podSelector:
            matchLabels:
              app.kubernetes.io/name: emqx
      ports:
        - {port: ekka, protocol: TCP}
        - {port: gen-rpc, protocol: TCP}
---
apiVersion: networking.k8s.io/v1
kind: NetworkPolicy
metadata:
  name: mongo-from-backend
spec:
  podSelector:
    matchLabels:
      app.kubernetes.io/name: mongo
  policyTypes: ["Ingress"]
  ingress:
    - from:
        - podSelector:
            matchLabels:
              app.kubernetes.io/name: backend
        - podSelector:
            matchLabels:
              app.kubernetes.io/name: mongo
        - podSelector:
            matchLabels:
              app.kubernetes.io/name: mongo-rs-initiate
      ports:
        - {port: mongodb, protocol: TCP}
---
apiVersion: networking.k8s.io/v1
kind: NetworkPolicy
metadata:
  name: ingest-whep-from-backend
spec:
  podSelector:
    matchLabels:
      app.kubernetes.io/name: ingest
  policyTypes: ["Ingress"]
  ingress:
    - from:
        - podSelector:
            matchLabels:
              app.kubernetes.io/name: backend
      ports:
        - {port: whep, protocol: TCP}
---
# WebRTC media: the browsers send ICE checks and RTCP to the ingest pod's own address, on ports aiortc picks per
# session; admit UDP from the officers' network (replace the example range with yours). The pod network must be
# routed to that network (a VPC-native CNI, or BGP); docs/deployment.md, "Live video".
apiVersion: networking.k8s.io/v1
kind: NetworkPolicy
metadata:
  name: ingest-media-from-officers
spec:
  podSelector:
    matchLabels:
      app.kubernetes.io/name: ingest
  policyTypes: ["Ingress"]
  ingress:
    - from:
        - ipBlock:
            cidr: 10.20.0.0/16
      ports:
        - {protocol: UDP}
