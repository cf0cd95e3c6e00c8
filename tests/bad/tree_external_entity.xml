<!-- expect: 2:1: document type declarations are not allowed -->
<!DOCTYPE root [ <!ENTITY secret SYSTEM "file:///etc/passwd"> ]>
<root BTCPP_format="4">
  <BehaviorTree ID="Main">
    <Script code="x:='&secret;'"/>
  </BehaviorTree>
</root>
