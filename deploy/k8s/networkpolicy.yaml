# Nothing in the namespace accepts connections unless a policy below admits them: the back end from anywhere
# (the one exposed Service), the broker and the live-video servers from the namespace's pods, the database
# from the back end and the replica-set job, and each cluster's members from each other. Egress stays open.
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
  name: ingest-whep-from-namespace
spec:
  podSelector:
    matchLabels:
      app.kubernetes.io/name: ingest
  policyTypes: ["Ingress"]
  ingress:
    - from:
        - podSelector: {}
      ports:
        - {port: whep, protocol: TCP}
